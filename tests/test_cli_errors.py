"""The command line's refusals: options that cannot apply, out-of-range values, requests too large for
the device or the memory, interrupts. Each is one message naming what was wrong, exit status 2 (130
for Ctrl-C, 143 for SIGTERM), no traceback and no file left behind."""
import json
import signal
import subprocess
import sys

import numpy as np
import OpenImageIO as oiio
import pytest
from gbuffer_files import vector, write_exr

from phongcl import cli, gbuffer, reference, runtime
from phongcl.scene import load_scene

PROCEDURAL = "format = 'phongcl/1'\n[gbuffer]\nprocedural = 'spheres'\nwidth = 16\nheight = 9\n" \
             "[[lights]]\ntype = 'point'\nposition = [0, 2, -3]\nintensity = 3\n"


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(PROCEDURAL)
    return path


def run(argv):
    """cli.main's status; argparse's refusals (SystemExit) count as their status too."""
    try:
        return cli.main([str(a) for a in argv])
    except SystemExit as exc:
        return exc.code


def only_files(tmp_path, *names):
    """Nothing but `names` in tmp_path: no output, no temporary .NAME.XXXX file."""
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)


@pytest.fixture
def no_shading(monkeypatch):
    """Fail the test if a G-buffer is loaded or ray-cast: the refusal must come first."""
    def must_not_run(*args, **kwargs):
        raise AssertionError("the G-buffer was made before the options were checked")
    monkeypatch.setattr(gbuffer, "load_gbuffer", must_not_run)
    monkeypatch.setattr(gbuffer, "procedural", must_not_run)


def srgb_iec(linear):
    """IEC 61966-2-1's sRGB encoding, written out here as the tests' own oracle."""
    x = np.asarray(linear, np.float64)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.abs(x) ** (1 / 2.4) - 0.055)


def read(path):
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)        # the stored values, not premultiplied on reading
    inp = oiio.ImageInput.open(str(path), config)
    spec = inp.spec()
    pixels = np.asarray(inp.read_image(0, 0, 0, spec.nchannels, "float"))
    inp.close()
    return pixels, list(spec.channelnames), spec


# --- --space: options that cannot apply, coverage, header ----------------------------------------

@pytest.mark.parametrize("output, options, named", [
    ("x.exr", ["--aovs"], "--aovs"), ("x.exr", ["--per-light"], "--per-light"),
    ("x.png", ["--tonemap", "reinhard"], "--tonemap"), ("x.exr", ["--aovs", "--tonemap", "none"], "--aovs, --tonemap"),
    ("x.png", ["--half"], "--half"), ("x.tif", ["--compression", "piz"], "--compression"),
    ("x.exr", ["--bits", "16"], "--bits")])
def test_space_refuses_options_that_cannot_apply(scene, tmp_path, capsys, no_shading, output, options, named):
    assert run(["shade", scene, "-o", tmp_path / output, "--space", "hsv", *options]) == 2
    err = capsys.readouterr().err
    assert f"{output}: {named}" in err and "Traceback" not in err
    only_files(tmp_path, "s.toml")


def gbuffer_with_coverage(tmp_path):
    """A view-space G-buffer file with coverage 0.5 on column 3, background on column 0, a data window
    inside a larger display window, a pixel aspect and a studio attribute."""
    h, w = 6, 8
    P = np.zeros((h, w, 3)); P[..., 2] = -4.0; P[..., 0] = np.linspace(-1, 1, w)
    N = np.zeros((h, w, 3)); N[..., 2] = 1.0
    A = np.ones((h, w)); A[:, 3] = 0.5; A[:, 0] = 0.0; N[:, 0] = 0.0; P[:, 0] = 0.0
    write_exr(tmp_path / "in.exr", {**vector("P", P), **vector("N", N), "A": A}, window=(3, 2, 16, 12),
              attributes={"studio:shot": "A01", "PixelAspectRatio": 1.25})
    path = tmp_path / "s.toml"
    path.write_text("format = 'phongcl/1'\n[camera]\nposition = [0, 0, 0]\nlook_at = [0, 0, -1]\n"
                    "[gbuffer]\npath = 'in.exr'\nspace = 'view'\n[[lights]]\ntype = 'point'\nposition = [0, 2, 0]\n")
    return path, A


def test_space_exr_keeps_coverage_windows_metadata_and_takes_half_and_compression(tmp_path, device):
    scene_path, coverage = gbuffer_with_coverage(tmp_path)
    out = tmp_path / "out.exr"
    assert cli.main(["shade", str(scene_path), "-o", str(out), "--space", "srgb", "--half",
                     "--compression", "piz"]) == 0
    pixels, names, spec = read(out)
    assert names == ["R", "G", "B", "A"] and spec.getattribute("phongcl:colour_space") == "srgb"
    assert (spec.x, spec.y, spec.width, spec.height) == (3, 2, 8, 6)
    assert (spec.full_width, spec.full_height) == (16, 12)
    assert spec.get_float_attribute("PixelAspectRatio") == 1.25
    assert spec.getattribute("studio:shot") == "A01"
    assert spec.getattribute("compression") == "piz" and str(spec.format) == "half"
    assert json.loads(spec.getattribute("phongcl:settings"))["output"]["space"] == "srgb"
    assert spec.getattribute("phongcl:sceneText") == scene_path.read_text()
    np.testing.assert_array_equal(pixels[..., 3], coverage)          # 0.5 stays 0.5 (half holds it exactly)
    # straight colour: the encoded surface colour itself on the half-covered column, not alpha times it
    straight = reference.shade(load_scene(scene_path)).astype(np.float64)
    hit = coverage > 0
    np.testing.assert_allclose(pixels[..., :3][hit], srgb_iec(straight[..., :3])[hit], rtol=2e-3, atol=2e-3)


def test_space_png_alpha_is_the_coverage(tmp_path, device):
    scene_path, coverage = gbuffer_with_coverage(tmp_path)
    out = tmp_path / "out.png"
    assert cli.main(["shade", str(scene_path), "-o", str(out), "--space", "srgb"]) == 0
    pixels, _, _ = read(out)
    framed = np.zeros((12, 16), np.float32)                # the display window; the data window at (3, 2)
    framed[2:8, 3:11] = np.rint(coverage * 255) / 255
    np.testing.assert_allclose(pixels[..., 3], framed, atol=1e-6)


# --- exposure --------------------------------------------------------------------------------

@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e6", "65", "-64.5", "two"])
def test_exposure_must_be_finite_and_within_64_stops(scene, tmp_path, capsys, value):
    for argv in (["shade", scene, "-o", tmp_path / "x.png", f"--exposure={value}"],
                 ["convert", tmp_path / "in.exr", tmp_path / "x.png", "--to", "srgb", f"--exposure={value}"]):
        assert run(argv) == 2
        err = capsys.readouterr().err
        assert "--exposure" in err and "from -64 to 64" in err and "Traceback" not in err
    only_files(tmp_path, "s.toml")


def test_exposure_at_the_limit_is_accepted(scene, tmp_path, device):
    out = tmp_path / "x.png"
    assert cli.main(["shade", str(scene), "-o", str(out), "--exposure", "-64"]) == 0
    pixels, _, _ = read(out)
    # 2^-64 of colours below ~1e3 is below half an 8-bit code step once encoded: black where covered
    assert np.all(pixels[..., :3] == 0) and pixels[..., 3].max() == 1


# --- options for another format --------------------------------------------------------------

@pytest.mark.parametrize("output, options, named", [
    ("x.png", ["--half"], "--half"), ("x.jpg", ["--compression", "zip"], "--compression"),
    ("x.tif", ["--half", "--compression", "piz"], "--half, --compression"),
    ("x.exr", ["--tonemap", "reinhard"], "--tonemap"), ("x.exr", ["--exposure", "1"], "--exposure"),
    ("x.exr", ["--bits", "16"], "--bits"), ("x.exr", ["--exposure", "0", "--bits", "8"], "--exposure, --bits")])
def test_options_for_another_format_are_refused(scene, tmp_path, capsys, no_shading, output, options, named):
    assert run(["shade", scene, "-o", tmp_path / output, *options]) == 2
    err = capsys.readouterr().err
    assert f"{output}: {named} appl" in err and "Traceback" not in err
    only_files(tmp_path, "s.toml")


def test_library_write_output_refuses_them_too(tmp_path):
    from phongcl.compositing import Render, write_output
    from phongcl.images import OutputError

    r = Render(colour=np.full((2, 3, 3), 0.5, np.float32), alpha=np.ones((2, 3), np.float32))
    with pytest.raises(OutputError, match=r"x\.exr: --exposure applies only to PNG"):
        write_output(tmp_path / "x.exr", r, exposure=1.0)
    with pytest.raises(OutputError, match=r"x\.png: --half, --compression apply only to EXR"):
        write_output(tmp_path / "x.png", r, half=True, compression="piz")
    only_files(tmp_path)


def test_convert_refuses_bits_for_a_float_output(tmp_path, capsys):
    write_exr(tmp_path / "in.exr", {"R": np.ones((2, 3)), "G": np.ones((2, 3)), "B": np.ones((2, 3))})
    assert run(["convert", tmp_path / "in.exr", tmp_path / "x.exr", "--to", "hsv", "--bits", "16"]) == 2
    assert "x.exr: --bits applies only to" in capsys.readouterr().err
    only_files(tmp_path, "in.exr")


# --- too large, bad values, wrong files ---------------------------------------------------------

def test_a_buffer_past_the_device_limit_is_a_device_error(device):
    limit = device.device.max_mem_alloc_size
    with pytest.raises(runtime.DeviceError) as info:
        device.empty(limit + (1 << 20))           # OpenCL: CL_INVALID_BUFFER_SIZE above the limit
    message = str(info.value)
    assert f"{(limit + (1 << 20)) / 2**20:.0f} MiB" in message and f"{limit / 2**20:.0f} MiB" in message
    assert "CL_DEVICE_MAX_MEM_ALLOC_SIZE" in message and "global memory" in message


def test_size_too_large_for_the_device_is_a_clean_error(scene, tmp_path, capsys, device):
    """A procedural G-buffer whose 24 bytes per pixel pass the device's largest buffer: a DeviceError
    (or, where the host cannot even reserve the array, the out-of-memory message), never a traceback."""
    w = 65536
    h = device.device.max_mem_alloc_size // (24 * w) + 1
    if h > cli.MAX_SIDE:
        pytest.skip("this device takes buffers larger than the largest --size")
    assert run(["shade", scene, "-o", tmp_path / "x.png", "--size", f"{w}x{h}"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert "CL_DEVICE_MAX_MEM_ALLOC_SIZE" in err or "not enough memory" in err
    only_files(tmp_path, "s.toml")


def test_size_is_capped_per_side(scene, tmp_path, capsys, no_shading):
    assert run(["shade", scene, "-o", tmp_path / "x.png", "--size", "100000000x100000000"]) == 2
    err = capsys.readouterr().err
    assert "argument --size: expected WIDTHxHEIGHT" in err and "1 to 65536" in err
    assert "--size: --size" not in err


def test_memory_error_is_reported_not_raised(tmp_path, capsys, monkeypatch):
    def no_memory(*args, **kwargs):
        raise MemoryError("Unable to allocate 96.0 GiB for an array with shape (6, 65536, 65536)")
    monkeypatch.setattr(gbuffer, "procedural", no_memory)
    assert cli.main(["gbuffer", "spheres", "-o", str(tmp_path / "g.exr")]) == 2
    err = capsys.readouterr().err
    assert "phongcl: error: not enough memory for gbuffer: Unable to allocate 96.0 GiB" in err
    only_files(tmp_path)


def test_gbuffer_seed_must_not_be_negative(tmp_path, capsys, no_shading):
    assert run(["gbuffer", "spheres", "-o", tmp_path / "g.exr", "--seed", "-1"]) == 2
    assert "argument --seed: expected a whole number >= 0, got '-1'" in capsys.readouterr().err
    only_files(tmp_path)


@pytest.mark.parametrize("name, got", [("g1", "no extension"), ("x.toml", ".toml"), ("g.png", ".png")])
def test_gbuffer_output_must_be_exr_before_ray_casting(tmp_path, capsys, no_shading, name, got):
    assert run(["gbuffer", "spheres", "-o", tmp_path / name]) == 2
    err = capsys.readouterr().err
    assert f"{name}: -o: a G-buffer is written as OpenEXR: expected a .exr file, got {got}" in err
    only_files(tmp_path)


def test_a_name_that_several_devices_contain_is_refused(monkeypatch):
    """'xeon' or 'intel' is in both PoCL's and Intel's CPU device labels here: the first of them had
    been taken silently. Now refused, naming each match, unless the text is the whole label, name or
    platform of one platform's devices; within one platform ('pocl' with two PoCL devices, two
    identical GPUs) the first match is taken, as before."""
    import pyopencl as cl

    def info(index, platform, name, version):
        return runtime.DeviceInfo(index=index, platform=platform, name=name, version=version, compute_units=2,
                                  device_type="CPU", global_mem_bytes=2**30, device=None)

    fake = [info(0, "Intel(R) OpenCL", "Intel(R) Xeon(R) Processor", "OpenCL 3.1 (Build 0)"),
            info(1, "Portable Computing Language", "pthread-Intel(R) Xeon(R) Processor", "OpenCL 3.0 PoCL"),
            info(2, "Other", "GPU", "OpenCL 1.2"), info(3, "Other", "GPU 2", "OpenCL 1.2"),
            info(4, "Portable Computing Language", "cpu-basic", "OpenCL 3.0 PoCL")]
    monkeypatch.setattr(runtime, "_DEVICES", fake)
    for text in ("xeon", "INTEL"):
        with pytest.raises(runtime.DeviceError, match=rf"'{text}' matches devices of 2 platforms: 0: Intel\(R\) "
                                                      r"OpenCL: .*; 1: Portable Computing Language: .*give the index"):
            runtime.select_device(text)
    assert runtime.select_device("Intel(R) OpenCL").index == 0
    assert runtime.select_device("pocl").index == 1           # two PoCL devices: the first, as before
    assert runtime.select_device("Portable Computing Language").index == 1
    assert runtime.select_device("gpu").index == 2            # one platform: its first match
    assert runtime.select_device("gpu 2").index == 3
    assert runtime.device_type_name(cl.device_type.CPU) == "CPU"     # pyopencl's to_string: "ALL | CPU"
    assert runtime.device_type_name(cl.device_type.CPU | cl.device_type.GPU) == "CPU | GPU"


def test_device_from_the_environment_is_named(monkeypatch, capsys):
    n = len(runtime.list_devices())
    monkeypatch.setenv("PHONGCL_DEVICE", str(n + 98))
    with pytest.raises(runtime.DeviceError, match=rf"^PHONGCL_DEVICE={n + 98}: device index {n + 98} out of range"):
        runtime.select_device()
    assert cli.main(["devices"]) == 0                # the list is what helps to pick a good value
    out, err = capsys.readouterr()
    assert f"PHONGCL_DEVICE={n + 98}" in err and "warning" in err and " 0: " in out
    monkeypatch.setenv("PHONGCL_DEVICE", "no-such-device-xyz")
    with pytest.raises(runtime.DeviceError, match="^PHONGCL_DEVICE=no-such-device-xyz: no OpenCL device matches"):
        runtime.select_device()
    with pytest.raises(runtime.DeviceError, match=f"^device index {n + 98} out of range"):   # not from the variable
        runtime.select_device(str(n + 98))


# --- interrupts -----------------------------------------------------------------------------------

# A child `phongcl shade` that signals itself once the output is written to its temporary file,
# just before the rename (images.atomic_write calls os.replace).
SIGNAL_BEFORE_RENAME = """
import os, signal, sys
from phongcl import cli
real_replace = os.replace
def replace(src, dst):
    os.kill(os.getpid(), getattr(signal, sys.argv[1]))
    return real_replace(src, dst)
os.replace = replace
sys.exit(cli.main(sys.argv[2:]))
"""


@pytest.mark.parametrize("signame, status, said", [("SIGINT", 130, "phongcl: interrupted"),
                                                     ("SIGTERM", 143, "phongcl: terminated")])
def test_a_signal_during_the_write_leaves_no_file(scene, tmp_path, signame, status, said):
    done = subprocess.run([sys.executable, "-c", SIGNAL_BEFORE_RENAME, signame, "shade", str(scene), "-o",
                           str(tmp_path / "x.png")], capture_output=True, text=True, timeout=300)
    assert done.returncode == status, done.stderr
    assert said in done.stderr and "Traceback" not in done.stderr
    only_files(tmp_path, "s.toml")


# A child `phongcl` that signals itself SIGINT while the command's modules load (at phongcl.cli's
# import of NumPy) or while its arguments are parsed: outside the work's own handling.
SIGINT_EARLY = """
import builtins, os, signal, sys
when = sys.argv[1]
if when in ("import", "wrapped"):
    real_import = builtins.__import__
    def importing(name, *args, **kwargs):
        if name == "numpy" and "numpy" not in sys.modules:
            if when == "wrapped":          # a library re-raising the interrupt as its own error
                try:
                    raise KeyboardInterrupt
                except KeyboardInterrupt as exc:
                    raise ImportError("numpy failed to import") from exc
            os.kill(os.getpid(), signal.SIGINT)
        return real_import(name, *args, **kwargs)
    builtins.__import__ = importing
    from phongcl.console import main
else:
    from phongcl import cli
    real_build = cli.build_parser
    def build():
        os.kill(os.getpid(), signal.SIGINT)
        return real_build()
    cli.build_parser = build
    main = cli.main
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.parametrize("when", ["import", "wrapped", "parse"])
def test_ctrl_c_before_the_work_is_130_without_a_traceback(scene, tmp_path, when):
    """README: Ctrl-C exits with status 130. While the modules load (~0.2 s) or the arguments are
    parsed it had given a traceback (and the signal's own exit status)."""
    done = subprocess.run([sys.executable, "-c", SIGINT_EARLY, when, "shade", str(scene), "-o", str(tmp_path / "x.png")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 130, done.stderr
    assert done.stderr.strip() == "phongcl: interrupted"
    only_files(tmp_path, "s.toml")


def test_main_puts_the_callers_sigterm_handler_back(scene, tmp_path, device):
    before = signal.getsignal(signal.SIGTERM)
    assert cli.main(["shade", str(scene), "-o", str(tmp_path / "x.exr")]) == 0
    assert signal.getsignal(signal.SIGTERM) == before


# --- help texts -----------------------------------------------------------------------------------

def test_help_texts(capsys):
    assert run(["shade", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for fragment in (".jpg", ".tif", "straight alpha", "named by the light's `name`", "light<k>_<type>",
                     "from -64 to 64"):
        assert fragment in text, fragment
    assert run(["gbuffer", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for fragment in ("which procedural scene", "G-buffer file to write (.exr", "default 640x360", "(default 7)",
                     "device index or name"):
        assert fragment in text, fragment
    assert f"each side 1 to {cli.MAX_SIDE}" in text


# --- phongcl bench: its inputs are checked before the run -------------------------------------

@pytest.mark.parametrize("make,argv,said", [
    (lambda t: (t / "afile").write_text("x"), ["--report", "{t}/afile"], "--report: expected a folder, found a file"),
    (lambda t: (t / "adir").mkdir(), ["--json", "{t}/adir"], "--json: expected a file name, found a folder"),
    (lambda t: (t / "c.json").write_text("[]"), ["--compare", "{t}/c.json"], "--compare: not a pytest-benchmark JSON"),
    (lambda t: (t / "c.json").write_text('{"benchmarks": 5}'), ["--compare", "{t}/c.json"], "not a pytest-benchmark"),
    (lambda t: (t / "r").mkdir() or (t / "r" / "benchmark.json").write_text('{"benchmarks": []}'),
     ["--report", "{t}/r", "--compare", "{t}/r/benchmark.json"], "--compare names the file this run writes"),
    (lambda t: (t / "c.json").write_text('{"benchmarks": []}'), ["--json", "{t}/c.json", "--compare", "{t}/c.json"],
     "--compare names the file this run writes (--json)"),
    (lambda t: None, ["--full", "--preset", "tiny"], "--full is --preset full: not with --preset tiny"),
    (lambda t: None, ["--device", "no-such-device-xyz"], "no OpenCL device matches 'no-such-device-xyz'"),
    (lambda t: None, ["--json", "{t}/x.json", "--benchmark-disable"], "--json with --benchmark-disable"),
])
def test_bench_inputs_are_checked_before_the_run(tmp_path, capsys, make, argv, said):
    make(tmp_path)
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    argv = [a.replace("{t}", str(tmp_path)) for a in argv]
    assert run(["bench", "--preset", "tiny", "--no-progress", *argv]) == 2
    err = capsys.readouterr().err
    assert said in err and "Traceback" not in err, err
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before   # inputs untouched


def test_bench_keyword_that_matches_nothing(tmp_path, capsys):
    assert run(["bench", "--preset", "tiny", "--no-progress", "--report", tmp_path / "r", "-k", "zzz_nothing"]) == 2
    assert "-k 'zzz_nothing': no benchmark case of preset 'tiny' matches" in capsys.readouterr().err


def test_compare_matches_cases_not_only_names():
    """Presets reuse test names for other sizes: a 48x32 case is no comparison for a 1080p one."""
    from phongcl.benchmark.report import Run, compare_rows

    def run_of(width):
        return Run(machine={}, commit={}, datetime="", records=[
            {"name": "test_shade[blinn]", "case": {"width": width}, "kernel_median_s": 0.01, "wall_median_s": 0.01}])
    assert len(compare_rows(run_of(48), run_of(48))) == 1
    assert compare_rows(run_of(48), run_of(1920)) == []


# --- the other commands ---------------------------------------------------------------------

def test_version_and_python_m(capsys):
    from phongcl import __version__
    assert run(["--version"]) == 0 and capsys.readouterr().out.strip() == f"phongcl {__version__}"
    done = subprocess.run([sys.executable, "-m", "phongcl", "--version"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.strip() == f"phongcl {__version__}"
    assert run([]) == 2 and "required: COMMAND" in capsys.readouterr().err


@pytest.mark.parametrize("output,said", [("polar.txt", "-o: expected a .png, .svg, .pdf file, got .txt"),
                                         ("polar", "got no extension"),
                                         ("afile/p.png", "afile is a file, not a folder")])
def test_light_plot_output_is_checked(tmp_path, capsys, output, said):
    from pathlib import Path
    (tmp_path / "afile").write_text("x")
    ies = Path(__file__).resolve().parents[1] / "scenes" / "ies" / "narrow_spot.ies"
    assert run(["light", "plot", ies, "-o", tmp_path / output]) == 2
    assert said in capsys.readouterr().err


def test_inspect_refuses_a_folder_and_a_layer_of_an_npz(tmp_path, capsys):
    assert run(["inspect", tmp_path]) == 2 and "is a folder" in capsys.readouterr().err
    P = np.zeros((2, 3, 3)); P[..., 2] = -1
    N = np.zeros((2, 3, 3)); N[..., 2] = 1
    np.savez(tmp_path / "g.npz", P=P, N=N)
    assert run(["inspect", tmp_path / "g.npz", "--layer", "Main"]) == 2
    assert "--layer Main: an .npz G-buffer has no layers" in capsys.readouterr().err


def test_bench_report_drops_an_earlier_runs_plots_and_says_what_was_not_measured(tmp_path):
    """A plot this run has no data for is removed from a reused report folder (it would pass for
    this run's), and the terminal summary says "not measured" rather than "nan"."""
    from phongcl.benchmark import report
    (tmp_path / "run.json").write_text('{"benchmarks": []}')
    out = tmp_path / "r"
    out.mkdir()
    (out / "throughput_vs_resolution.png").write_bytes(b"an earlier run's")
    report.write_report(tmp_path / "run.json", out)
    assert not (out / "throughput_vs_resolution.png").exists() and (out / "summary.md").is_file()
    text = report.terminal_summary(report.load(tmp_path / "run.json"))
    assert "FMA peak not measured, copy not measured" in text and "nan" not in text


def test_a_jpeg_too_wide_is_refused_before_shading(tmp_path, capsys):
    from phongcl.cli import main
    out = tmp_path / "wide.jpg"
    assert main(["shade", "scenes/spheres.toml", "--size", "65501x1", "-o", str(out)]) == 2
    assert "a JPEG holds at most 65500 pixels a side" in capsys.readouterr().err
    assert not out.exists()
