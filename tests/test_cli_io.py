"""The command line, files in and out, the program cache and build errors."""
import os
import numpy as np
import pyopencl as cl
import pytest

import phongcl
from phongcl import cli, runtime
from phongcl.gbuffer import read_gbuffer
from phongcl.images import read_image, srgb_encode
from phongcl.scene import GBufferSpec, load_scene
from testscenes import SCENES

SCENE = """
format = "phongcl/1"
[camera]
look_at = [0, -0.3, -1]
[gbuffer]
{gbuffer}
[[lights]]
type = "point"
position = [0, 2, -5]
intensity = 3
[[lights]]
type = "directional"
direction = [0.2, -1, -0.3]
"""


@pytest.fixture
def procedural_scene(tmp_path):
    path = tmp_path / "spheres.toml"
    path.write_text(SCENE.format(gbuffer='procedural = "spheres"\nwidth = 64\nheight = 36'))
    return path


def test_shade_exr_is_float_rgba_of_the_library_result(procedural_scene, tmp_path, device):
    out = tmp_path / "out.exr"
    assert cli.main(["shade", str(procedural_scene), "-o", str(out)]) == 0
    pixels, names = read_image(out)
    assert names == ["R", "G", "B", "A"] and pixels.shape == (36, 64, 4)
    expected = phongcl.reference.shade(load_scene(procedural_scene), device=device)
    np.testing.assert_allclose(pixels, expected, atol=1e-4, rtol=1e-4)


def srgb_iec(linear):
    """The sRGB transfer function written out from IEC 61966-2-1 (the test's own oracle), of the clamp to [0, 1]."""
    x = np.clip(np.asarray(linear, np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def test_shade_png_is_srgb_of_clamped(procedural_scene, tmp_path, device):
    out = tmp_path / "out.png"
    assert cli.main(["shade", str(procedural_scene), "-o", str(out), "--specular", "phong"]) == 0
    pixels, names = read_image(out)
    sc = load_scene(procedural_scene).with_overrides(specular="phong")
    linear = phongcl.reference.shade(sc, device=device)
    np.testing.assert_allclose(pixels[..., :3], srgb_iec(linear[..., :3]), atol=1.01 / 255)
    np.testing.assert_array_equal(pixels[..., 3], linear[..., 3])


def test_size_and_verbose(procedural_scene, tmp_path, capsys):
    out = tmp_path / "small.exr"
    assert cli.main(["shade", str(procedural_scene), "-o", str(out), "--size", "20x10", "-v"]) == 0
    assert read_image(out)[0].shape == (10, 20, 4)
    err = capsys.readouterr().err
    for stage in ("build", "upload", "kernel", "download", "read", "write"):
        assert stage in err


GONIOMETRIC = """
[[lights]]
type = "goniometric"
position = [0, 3, -5]
direction = [0, -1, -0.2]
up = [0, 0, -1]
intensity = 0.01
distribution = {{ vertical = {vertical}, horizontal = [0], candela = [[300, 200, 60, 0]] }}
"""


@pytest.mark.parametrize("vertical, engine", [("[0, 30, 60, 90]", "engine: fast\n"),
                                              ("[0, 33.33333, 66.66667, 90]", "engine: simple (the fast path cannot "
                                                                              "shade goniometric light table")])
def test_verbose_names_the_engine_and_why_auto_fell_back(procedural_scene, tmp_path, capsys, vertical, engine):
    """A table on 30-degree steps takes the fast kernel; one on steps of a third of 100 degrees
    has no even grid (phongcl.ies.even_grid), and --verbose says so."""
    scene = tmp_path / "gonio.toml"
    scene.write_text(procedural_scene.read_text() + GONIOMETRIC.format(vertical=vertical))
    assert cli.main(["shade", str(scene), "-o", str(tmp_path / "g.exr"), "--size", "20x10", "-v"]) == 0
    assert engine in capsys.readouterr().err


def test_never_overwrites_an_input(tmp_path, capsys):
    gb_path = tmp_path / "g.exr"
    assert cli.main(["gbuffer", "plane", "-o", str(gb_path), "--size", "8x6"]) == 0
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE.format(gbuffer='path = "g.exr"'))
    before = gb_path.read_bytes()
    assert cli.main(["shade", str(scene), "-o", str(gb_path)]) == 2
    assert "refusing to overwrite an input" in capsys.readouterr().err
    assert gb_path.read_bytes() == before


def test_unwritable_output_leaves_nothing(procedural_scene, tmp_path, capsys):
    assert cli.main(["shade", str(procedural_scene), "-o", str(tmp_path / "nodir" / "x.exr")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert cli.main(["shade", str(procedural_scene), "-o", str(tmp_path / "x.bmpx")]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spheres.toml"]


def test_gbuffer_file_round_trip_shades_like_procedural(tmp_path, device):
    gb_path = tmp_path / "g.exr"
    assert cli.main(["gbuffer", "spheres", "-o", str(gb_path), "--size", "48x27"]) == 0
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE.format(gbuffer='path = "g.exr"'))   # no [[materials]]: the file's own table
    sc = load_scene(scene)
    from_file = phongcl.shade(sc, device=device)
    proc = phongcl.procedural("spheres", 48, 27, phongcl.scene.Camera(), device=device)
    from_proc = phongcl.reference.shade(sc, proc)
    # the file holds the default camera's G-buffer; shading it from the scene's camera changes only V
    np.testing.assert_array_equal(from_file[..., 3], from_proc[..., 3])
    np.testing.assert_allclose(from_file, from_proc, atol=1e-4, rtol=1e-4)


def test_depth_only_gbuffer_rebuilds_position(tmp_path, device):
    cam = phongcl.scene.Camera(position=(0.5, 1.0, 2.0), look_at=(0.0, -0.5, -8.0), fov_y=45.0)
    gb = phongcl.procedural("spheres", 40, 24, cam, device=device)
    view = (gb.position - cam.position) @ cam.world_from_camera()[:3, :3]
    planar = np.where(gb.hit, -view[..., 2], 1e10)
    radial = np.where(gb.hit, np.linalg.norm(view, axis=-1), 1e10)
    for kind, depth in (("planar", planar), ("radial", radial)):
        path = tmp_path / f"{kind}.npz"
        np.savez(path, depth=depth, N=gb.normal)
        rebuilt = read_gbuffer(path, GBufferSpec(path=str(path), depth=kind), cam)
        np.testing.assert_array_equal(rebuilt.hit, gb.hit)
        np.testing.assert_allclose(rebuilt.position[gb.hit], gb.position[gb.hit], atol=2e-4)


def test_npz_with_mask_and_passes(tmp_path, device):
    rng = np.random.default_rng(0)
    P = rng.uniform(-1, 1, (6, 8, 3)) - [0, 0, 4]
    N = np.tile([0.0, 0.0, 1.0], (6, 8, 1))
    mask = np.ones((6, 8), bool)
    mask[0] = False
    path = tmp_path / "g.npz"
    np.savez(path, P=P, N=N, mask=mask, albedo=rng.uniform(0, 1, (6, 8, 3)), matid=np.zeros((6, 8)))
    gb = read_gbuffer(path, GBufferSpec(path=str(path)), phongcl.scene.Camera())
    assert gb.albedo is not None and gb.matid is not None and not gb.hit[0].any() and gb.hit[1:].all()


def test_devices_lists_the_default(capsys):
    assert cli.main(["devices"]) == 0
    out = capsys.readouterr().out
    assert "*" in out and "compute units" in out and "OpenCL" in out


def test_device_choice(monkeypatch):
    first = runtime.list_devices()[0]
    assert runtime.select_device("0").index == 0
    assert runtime.select_device(first.label).index == first.index      # a part shared across platforms is refused
    monkeypatch.setenv("PHONGCL_DEVICE", "0")
    assert runtime.select_device().index == 0
    with pytest.raises(runtime.DeviceError, match="no OpenCL device matches"):
        runtime.select_device("no-such-device-xyz")
    with pytest.raises(runtime.DeviceError, match="out of range"):
        runtime.select_device("99")


@pytest.mark.parametrize("given, expected", [(None, "1"), ("0", "0")], ids=["default", "kept"])
def test_pocl_affinity_default(given, expected):
    """Importing phongcl sets POCL_AFFINITY=1 for PoCL's threads unless the environment has a value."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "POCL_AFFINITY"}
    if given is not None:
        env["POCL_AFFINITY"] = given
    done = subprocess.run([sys.executable, "-c", "import os, phongcl; print(os.environ['POCL_AFFINITY'])"],
                          capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == expected


@pytest.mark.skipif(len(__import__("os").sched_getaffinity(0)) < 2, reason="one CPU: no mask to narrow")
def test_pocl_affinity_not_set_under_a_narrowed_cpu_mask():
    """Under taskset (a mask short of every CPU) phongcl leaves POCL_AFFINITY alone: PoCL would pin
    worker i to CPU i whatever the mask."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "POCL_AFFINITY"}
    code = ("import os; os.sched_setaffinity(0, {min(os.sched_getaffinity(0))}); import phongcl; "
            "print(os.environ.get('POCL_AFFINITY'))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "None"


def test_a_program_asked_for_by_threads_at_once_is_built_once(device):
    """Runtime.program builds under a lock: threads asking for the same new program at once share one
    build (and so one key for their kernels)."""
    import threading

    rt = runtime.Runtime(device.info)
    barrier = threading.Barrier(4)
    got = []

    def ask():
        barrier.wait()
        got.append(rt.program("limits.cl", {"PHONGCL_TEST_UNIQUE": threading.get_ident() % 1}))

    threads = [threading.Thread(target=ask) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(rt.builds) == 1 and len({id(p) for p in got}) == 1


def test_a_finished_threads_kernels_are_released(device, monkeypatch):
    """Runtime.thread_kernel keeps kernels per thread; a thread's go when it ends (a long-lived
    runtime used by short-lived threads must not grow without bound), the calling thread's stay."""
    import gc
    import threading
    import weakref

    import pyopencl as cl

    class TrackedKernel(cl.Kernel):          # pyopencl's Kernel takes no weak references itself
        pass

    monkeypatch.setattr(cl, "Kernel", TrackedKernel)
    rt = runtime.Runtime(device.info)
    name = rt.program("limits.cl").kernel_names.split(";")[0]
    refs = []
    for _ in range(3):
        thread = threading.Thread(target=lambda: refs.append(weakref.ref(rt.kernel("limits.cl", name))))
        thread.start()
        thread.join()
    gc.collect()
    assert len(refs) == 3 and all(ref() is None for ref in refs)
    mine = rt.kernel("limits.cl", name)
    assert rt.kernel("limits.cl", name) is mine


def test_installed_package_finds_its_kernels():
    names = {p.name for p in runtime.kernel_dir().iterdir()}
    assert {"shade.cl", "phong_types.h", "pow.h", "gbuffer.cl"} <= names


def test_build_error_names_file_and_shows_log(tmp_path, monkeypatch, device):
    (tmp_path / "broken.cl").write_text("__kernel void k(__global float *a) { a[0] = undefined_thing; }\n")
    monkeypatch.setattr(runtime, "kernel_dir", lambda: tmp_path)
    rt = runtime.Runtime(device.info)
    with pytest.raises(runtime.KernelBuildError) as info:
        rt.program("broken.cl")
    assert "kernels/broken.cl" in str(info.value) and "undefined_thing" in str(info.value)


def test_changed_header_or_option_rebuilds(tmp_path, monkeypatch, device):
    (tmp_path / "k.cl").write_text('#include "v.h"\n__kernel void k(__global int *a) { a[0] = VALUE + EXTRA; }\n')
    monkeypatch.setattr(runtime, "kernel_dir", lambda: tmp_path)
    rt = runtime.Runtime(device.info)

    def run(**defines):
        out = np.zeros(1, np.int32)
        buf = cl.Buffer(rt.context, cl.mem_flags.WRITE_ONLY, 4)
        rt.kernel("k.cl", "k", defines)(rt.queue, (1,), None, buf)
        cl.enqueue_copy(rt.queue, out, buf)
        return int(out[0])

    (tmp_path / "v.h").write_text("#define VALUE 1\n")
    assert run(EXTRA=0) == 1
    (tmp_path / "v.h").write_text("#define VALUE 2\n")
    assert run(EXTRA=0) == 2
    assert run(EXTRA=10) == 12
    n_builds = len(rt.builds)
    assert run(EXTRA=10) == 12 and len(rt.builds) == n_builds, "unchanged source and options reuse the program"
    assert all(runtime.CL_STD in b.options for b in rt.builds), "every program is built as OpenCL C 1.2"


def test_kernel_sources_are_read_again_only_when_they_may_have_changed(tmp_path, monkeypatch):
    """load_source looks at its files' stat() alone while they are older than RACY_NS at the last
    comparison of their contents (reading every file at each lookup had cost ~0.2 ms a colour call),
    reads a changed one again, and compares the contents of a recent one: a rewrite of the same size
    that keeps its modification time (within the clock's tick, or on a file server whose clock lags
    by seconds) still gives the new text."""
    import os
    from pathlib import Path
    (tmp_path / "k.cl").write_text('#include "v.h"\nK\n')
    (tmp_path / "v.h").write_text("#define VALUE 1\n")
    hour_ago = os.stat(tmp_path / "v.h").st_mtime_ns - 3600 * 10**9
    for name in ("k.cl", "v.h"):
        os.utime(tmp_path / name, ns=(hour_ago, hour_ago))
    monkeypatch.setattr(runtime, "kernel_dir", lambda: tmp_path)
    reads = []
    read_text = Path.read_text
    monkeypatch.setattr(Path, "read_text", lambda self, *a, **k: reads.append(self.name) or read_text(self, *a, **k))
    assert "VALUE 1" in runtime.load_source("k.cl") and sorted(reads) == ["k.cl", "v.h"]
    reads.clear()
    assert "VALUE 1" in runtime.load_source("k.cl") and reads == [], "old, unchanged files: stat() only"
    (tmp_path / "v.h").write_text("#define VALUE 22\n")                 # a new size and time
    assert "VALUE 22" in runtime.load_source("k.cl")
    kept = os.stat(tmp_path / "v.h").st_mtime_ns
    (tmp_path / "v.h").write_text("#define VALUE 33\n")                 # same size, same mtime
    os.utime(tmp_path / "v.h", ns=(kept, kept))
    assert "VALUE 33" in runtime.load_source("k.cl"), "a recent file is compared by its contents"
    # a file server whose clock runs 5 s behind, 1 s timestamps: a same-second rewrite keeps the mtime
    lagging = (os.stat(tmp_path / "v.h").st_mtime_ns - 5 * 10**9) // 10**9 * 10**9
    for text in ("#define VALUE 44\n", "#define VALUE 55\n"):
        (tmp_path / "v.h").write_text(text)
        os.utime(tmp_path / "v.h", ns=(lagging, lagging))
        assert text.strip() in runtime.load_source("k.cl")


def test_devices_are_listed_once_per_process(monkeypatch):
    """get_runtime() and select_device() do not enumerate the platforms again at each call (that
    was ~0.17 ms of every colour conversion call); the list is the same each time."""
    first = runtime.list_devices()
    monkeypatch.setattr(cl, "get_platforms", lambda: pytest.fail("platforms listed again"))
    again = runtime.list_devices()
    assert [d.label for d in again] == [d.label for d in first]
    again.clear()                                   # a caller's copy: the process's list stays whole
    assert len(runtime.list_devices()) == len(first)
    assert runtime.get_runtime() is runtime.get_runtime()


def test_output_into_a_closed_pipe_is_not_an_error():
    """`phongcl light info x.ies | head`: when the reader has gone, the command stops quietly with
    status 0 instead of a BrokenPipeError traceback."""
    import os
    import subprocess
    import sys

    read_end, write_end = os.pipe()
    os.close(read_end)                              # the reader is gone before the first write
    try:
        done = subprocess.run([sys.executable, "-m", "phongcl.cli", "light", "info",
                               str(SCENES / "ies" / "narrow_spot.ies")],
                              stdout=write_end, stderr=subprocess.PIPE, timeout=120)
    finally:
        os.close(write_end)
    assert done.returncode == 0, done.stderr.decode()
    assert b"Traceback" not in done.stderr


def test_png_rows_use_the_sub_filter_unless_one_is_named(tmp_path):
    """images.write_image_spec gives PNGs libpng's Sub filter (faster and smaller on renders than
    the adaptive default, see PNG_FILTER_SUB); an explicit png:filter, and other formats, are left
    alone. The pixels survive either way."""
    import OpenImageIO as oiio
    from phongcl.images import PNG_FILTER_SUB, write_image_spec
    pixels = np.arange(4 * 5 * 3, dtype=np.uint8).reshape(4, 5, 3)
    for name, named in (("a.png", None), ("b.png", 8), ("c.tif", None)):
        spec = oiio.ImageSpec(5, 4, 3, "uint8")
        if named is not None:
            spec.attribute("png:filter", named)
        write_image_spec(tmp_path / name, spec, pixels)
        expected = (PNG_FILTER_SUB if name.endswith(".png") else None) if named is None else named
        assert spec.getattribute("png:filter") == expected, name
        np.testing.assert_array_equal(oiio.ImageBuf(str(tmp_path / name)).get_pixels(oiio.UINT8), pixels)


def test_an_output_name_near_the_file_systems_limit_is_written(tmp_path):
    """A 249-byte name the file system takes: its temporary sibling (mkstemp adds ~10 characters to
    the stem) had been too long, failing after the shading."""
    from phongcl.cli import main
    out = tmp_path / ("a" * 245 + ".png")
    assert main(["shade", str(SCENES / "spheres.toml"), "-o", str(out), "--size", "8x8"]) == 0
    assert out.is_file() and [p.name for p in tmp_path.iterdir()] == [out.name]


def test_an_output_ending_in_a_slash_is_refused(tmp_path, capsys):
    """`-o out.png/` names a folder: refused (pathlib had dropped the slash and written out.png)."""
    from phongcl.cli import main
    out = str(tmp_path / "out.png") + "/"
    assert main(["shade", str(SCENES / "spheres.toml"), "-o", out, "--size", "8x8"]) == 2
    assert "expected a file name, not a folder" in capsys.readouterr().err and not list(tmp_path.iterdir())


def test_a_gbuffer_with_no_surface_pixels_gets_a_warning(tmp_path, capsys):
    """All-negative depth (an OpenGL signed view-z), all-zero normals: valid input, background only,
    and most likely a mistake, so shade says so (it had been silent)."""
    from phongcl.cli import main
    from phongcl.images import write_channels
    g = tmp_path / "g.exr"
    write_channels(g, np.concatenate([np.zeros((4, 6, 3), np.float32), np.full((4, 6, 1), -3.0, np.float32)], -1),
                   ["N.X", "N.Y", "N.Z", "Z"])
    scene = tmp_path / "s.toml"
    scene.write_text("[camera]\nposition = [0, 0, 0]\nlook_at = [0, 0, -1]\n[gbuffer]\npath = 'g.exr'\nspace = 'view'\n"
                     "[[lights]]\ntype = 'point'\n")
    assert main(["shade", str(scene), "-o", str(tmp_path / "o.exr")]) == 0
    assert "no surface pixels" in capsys.readouterr().err


def test_shade_file_is_the_command_as_a_library_call(tmp_path):
    """phongcl.shade_file.shade_file does what `phongcl shade` does (the CLI only parses and prints):
    the file, its time split, and warnings as Python warnings."""
    import OpenImageIO as oiio

    from phongcl import reference
    from phongcl.scene import load_scene
    from phongcl.shade_file import shade_file
    out = tmp_path / "o.exr"
    done = shade_file(SCENES / "spheres.toml", out, size=(24, 16))
    assert out.is_file() and done.gbuffer.shape == (16, 24)
    assert {"scene", "device", "read", "kernel", "write"} <= set(done.stats.as_dict())
    image = oiio.ImageBuf(str(out)).get_pixels(oiio.FLOAT)
    want = reference.shade(load_scene(SCENES / "spheres.toml"), size=(24, 16))
    np.testing.assert_allclose(image[..., :3], want[..., :3] * want[..., 3:], atol=1e-4, rtol=1e-4)
    dark = tmp_path / "dark.toml"
    dark.write_text('format = "phongcl/1"\n[gbuffer]\nprocedural = "plane"\nwidth = 8\nheight = 6\n')
    with pytest.warns(UserWarning, match="no \\[\\[lights\\]\\]"):
        shade_file(dark, tmp_path / "dark.exr")


def test_a_long_non_ascii_output_name_is_written(tmp_path):
    """The temporary sibling's stem is cut by bytes, not characters: 83 CJK characters + .png is
    253 bytes, which the file system takes."""
    from phongcl.cli import main
    out = tmp_path / ("\u6f22" * 83 + ".png")
    assert len(os.fsencode(out.name)) == 253
    assert main(["shade", str(SCENES / "spheres.toml"), "-o", str(out), "--size", "8x8"]) == 0
    assert out.is_file()


def test_import_phongcl_reaches_the_modules_the_readme_names():
    """In a fresh process (here other tests have imported them already): `import phongcl` is enough
    for phongcl.shade_file.shade_file and phongcl.fast.MAX_LIGHTS, as the README writes them."""
    import subprocess
    import sys
    code = "import phongcl; assert callable(phongcl.shade_file.shade_file) and phongcl.fast.MAX_LIGHTS > 0"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_a_child_forked_after_opencl_started_is_refused_not_hung():
    """A forked child inherits PoCL's state without its threads: its first kernel had waited forever.
    phongcl now says so at once (DeviceError): from get_runtime, and from a Runtime the parent made
    and the child uses (fast.shade takes one)."""
    import subprocess
    import sys
    code = """
import os, sys
import phongcl
from phongcl.runtime import DeviceError, get_runtime, list_devices
from phongcl import fast
from phongcl.shading import ShadeStats
list_devices()
rt = get_runtime()
scene = phongcl.load_scene(sys.argv[1])
gb = phongcl.load_gbuffer(scene, size=(16, 8))
from phongcl import colour
import numpy as np
converter = colour.Converter("rgb", "hsv", device=rt)
image = np.zeros((4, 3), np.float32)
uses = {"get_runtime": get_runtime, "a Runtime made in the parent": lambda: fast.shade(scene, gb, rt, ShadeStats()),
        "sync": lambda: rt.sync(rt.wrap(image, writable=True), image),
        "a Converter of no pixels": lambda: converter(rt.empty(16), rt.empty(16), 0).wait()}
for use, call in uses.items():
    pid = os.fork()
    if pid == 0:
        import signal
        signal.alarm(20)                      # a hang ends the child (and fails the test)
        try:
            call()
        except DeviceError as exc:
            os._exit(0 if "spawn" in str(exc) else 3)
        os._exit(4)
    _, status = os.waitpid(pid, 0)
    if os.waitstatus_to_exitcode(status):
        sys.exit(f"{use}: {os.waitstatus_to_exitcode(status)}")
"""
    done = subprocess.run([sys.executable, "-c", code, str(SCENES / "spheres.toml")], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, (done.returncode, done.stderr)


def test_outputs_drop_a_textures_own_header():
    """An output shaded from a mip-mapped texture (maketx) had kept textureformat 'Plain Texture',
    its wrap modes and fovcot, calling a one-level scanline file a texture; other metadata stays."""
    import OpenImageIO as oiio

    from phongcl.images import carry_header
    source = oiio.ImageSpec(4, 2, 3, "float")
    for name, value in (("textureformat", "Plain Texture"), ("wrapmodes", "black,black"), ("fovcot", 2.0),
                        ("Artist", "someone")):
        source.attribute(name, value)
    out = oiio.ImageSpec(4, 2, 4, "float")
    carry_header(out, source)
    names = {a.name for a in out.extra_attribs}
    assert not names & {"textureformat", "wrapmodes", "fovcot"} and out.getattribute("Artist") == "someone"


@pytest.mark.parametrize("origin, frame", [((-4, -4), (0, 0, 29, 15)), ((5, 3), (0, 0, 50, 30))],
                         ids=["overscan", "crop"])
def test_display_outputs_fill_the_display_window(tmp_path, origin, frame):
    """PNG, JPEG and TIFF keep no windows: they hold the frame (the display window), as a compositor
    expects, overscan cropped and a crop's surround transparent; the EXR keeps both windows. (They
    had held the data window: an overscan's border included, a crop's position lost.) Checked pixel
    by pixel against the EXR output placed by its windows."""
    import OpenImageIO as oiio

    from phongcl.cli import main
    h, w = 23, 37
    P = np.zeros((h, w, 3), np.float32)
    P[..., 2] = -5.0
    N = np.zeros_like(P)
    N[..., 2] = 1.0
    N[..., 0] = np.linspace(-0.5, 0.5, w)[None, :]              # a gradient, so misplaced pixels show
    spec = oiio.ImageSpec(w, h, 7, "float")
    spec.channelnames = ("P.X", "P.Y", "P.Z", "N.X", "N.Y", "N.Z", "A")
    spec.x, spec.y = origin
    spec.full_x, spec.full_y, spec.full_width, spec.full_height = frame
    out = oiio.ImageOutput.create(str(tmp_path / "g.exr"))
    assert out.open(str(tmp_path / "g.exr"), spec) and out.write_image(np.concatenate([P, N, np.ones((h, w, 1), np.float32)], -1))
    out.close()
    (tmp_path / "s.toml").write_text('[camera]\nfov_y = 60\n[gbuffer]\npath = "g.exr"\nspace = "view"\n'
                                     '[shading]\nbackground = [0.5, 0.5, 0.5]\n'
                                     '[[lights]]\ntype = "directional"\ndirection = [0, 0, -1]\n')
    assert main(["shade", str(tmp_path / "s.toml"), "-o", str(tmp_path / "o.exr")]) == 0
    assert main(["shade", str(tmp_path / "s.toml"), "-o", str(tmp_path / "o.png")]) == 0
    exr = oiio.ImageBuf(str(tmp_path / "o.exr"))
    assert (exr.spec().x, exr.spec().y, exr.spec().width) == (origin[0], origin[1], w)
    placed = np.zeros((frame[3], frame[2], 4), np.float32)
    x0, y0 = max(origin[0], 0), max(origin[1], 0)
    x1, y1 = min(origin[0] + w, frame[2]), min(origin[1] + h, frame[3])
    placed[y0:y1, x0:x1] = exr.get_pixels(oiio.FLOAT)[y0 - origin[1]:y1 - origin[1], x0 - origin[0]:x1 - origin[0]]
    png = oiio.ImageBuf(str(tmp_path / "o.png"))
    assert (png.spec().width, png.spec().height) == frame[2:]
    got = png.get_pixels(oiio.FLOAT)
    np.testing.assert_array_equal(got[..., 3], placed[..., 3])
    np.testing.assert_allclose(got[..., :3][placed[..., 3] > 0],
                               srgb_encode(placed[..., :3][placed[..., 3] > 0]), atol=0.6 / 255)
    # no alpha: around the data window what a background pixel holds, the background (it had been
    # black in a JPEG and, through --space cmy, CMY 0: white)
    for name, extra, want in (("o.jpg", [], srgb_encode(np.float32(0.5))), ("c.jpg", ["--space", "cmy"], 0.5)):
        assert main(["shade", str(tmp_path / "s.toml"), "-o", str(tmp_path / name), *extra]) == 0
        jpeg = oiio.ImageBuf(str(tmp_path / name)).get_pixels(oiio.FLOAT)
        assert jpeg.shape[:2] == (frame[3], frame[2])
        if origin[0] > 0:                                   # the crop: the frame's corner is surround
            np.testing.assert_allclose(jpeg[0, 0], want, atol=3 / 255)
    if origin[0] > 0:         # convert from an hsv file phongcl wrote: its recorded background there too
        assert main(["shade", str(tmp_path / "s.toml"), "-o", str(tmp_path / "hsv.exr"), "--space", "hsv"]) == 0
        assert main(["convert", str(tmp_path / "hsv.exr"), str(tmp_path / "k.jpg"), "--to", "srgb"]) == 0
        jpeg = oiio.ImageBuf(str(tmp_path / "k.jpg")).get_pixels(oiio.FLOAT)
        np.testing.assert_allclose(jpeg[0, 0], srgb_encode(np.float32(0.5)), atol=3 / 255)   # it had been black
