"""Goniometric lights: the IES LM-63 parser, symmetry expansion, scene keys, the kernel's table
lookup against the NumPy reference and against closed forms (spot and point lights), beam angles,
and `phongcl light info|plot`.

Expected values come from the formulas the test files are sampled from, from the spot/point light
models, or from the float64 NumPy reference -- never from the code under test.
"""
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

import phongcl
import testscenes as ts
from phongcl import ies
from phongcl.cli import main
from phongcl.gbuffer import finalize
from phongcl.scene import SceneError, load_scene, parse_scene
from phongcl.shading import goniometric_tables

ROOT = Path(__file__).resolve().parents[1]
SIZE = (48, 32)
ENGINES = ("simple", "fast")     # the readable kernel (goniometric.h) and the fast one (shade_fast.cl)
CAMERA = {"position": [0.0, 1.0, 0.0], "look_at": [0.0, -0.3, -6.0], "fov_y": 55.0}
MATERIALS = [{"ka": [0, 0, 0], "kd": [0.5, 0.5, 0.5], "ks": [0.1, 0.1, 0.1], "shininess": 8.0},
             {"ka": [0, 0, 0], "kd": [0.7, 0.7, 0.7], "ks": [0.05, 0.05, 0.05], "shininess": 8.0},
             {"ka": [0, 0, 0], "kd": [0.7, 0.2, 0.1], "ks": [0.6, 0.6, 0.6], "shininess": 64.0}]


def make_scene(lights, *, specular="blinn"):
    return parse_scene({"camera": CAMERA, "gbuffer": {"procedural": "studio"}, "materials": MATERIALS,
                        "shading": {"ambient": [0, 0, 0], "specular": specular}, "lights": lights})


@pytest.fixture(scope="module")
def studio(device_module):
    return phongcl.procedural("studio", *SIZE, make_scene([]).camera, device=device_module)


@pytest.fixture(scope="module")
def device_module():
    from phongcl.runtime import get_runtime
    return get_runtime(None)


def table(vertical, horizontal, formula):
    """An inline `distribution` sampled from formula(gamma, C) (degrees)."""
    cd = ies.sample(formula, vertical, horizontal)
    return {"vertical": [float(v) for v in vertical], "horizontal": [float(h) for h in horizontal],
            "candela": cd.tolist()}


def gonio(distribution, **keys):
    return {"type": "goniometric", "distribution": distribution, **keys}


# ---------------------------------------------------------------------------------------------
# Parser: a hand-written file, every header version, symmetry and vertical range.

HAND_WRITTEN = """IESNA:LM-63-1995
[TEST] hand written
[MANUFAC] phongcl tests
[MORE] second line
TILT=NONE
2 1500 0.5 4 2 1 2
0.1, 0.2, 0
1.0 0.95 60
0 30
60 90
0 90
100 80 40 0
90 70
30 0
"""


def test_hand_written_1995_file(tmp_path):
    path = tmp_path / "hand.ies"
    path.write_text(HAND_WRITTEN)
    f = ies.read_ies(path)
    assert f.version == "LM-63-1995"
    assert f.keywords == {"TEST": "hand written", "MANUFAC": "phongcl tests\nsecond line"}
    assert (f.n_lamps, f.lumens_per_lamp, f.candela_multiplier) == (2, 1500.0, 0.5)
    assert (f.units, f.width, f.length, f.height) == (2, 0.1, 0.2, 0.0)
    assert (f.ballast_factor, f.ballast_lamp_factor, f.input_watts) == (1.0, 0.95, 60.0)
    np.testing.assert_array_equal(f.vertical, [0, 30, 60, 90])
    np.testing.assert_array_equal(f.horizontal, [0, 90])
    np.testing.assert_array_equal(f.candela, [[100, 80, 40, 0], [90, 70, 30, 0]])
    assert f.symmetry == "quadrant"
    ph = f.photometry()                         # 0-90: mirrored into 0..360, times the multiplier 0.5
    np.testing.assert_array_equal(ph.horizontal, [0, 90, 180, 270, 360])
    np.testing.assert_array_equal(ph.candela, 0.5 * np.array([[100, 80, 40, 0], [90, 70, 30, 0], [100, 80, 40, 0],
                                                              [90, 70, 30, 0], [100, 80, 40, 0]]))


@pytest.mark.parametrize("version,first_line", [("LM-63-2019", "IES:LM-63-2019"),
                                                ("LM-63-2002", "IESNA:LM-63-2002"), ("LM-63-1995", "IESNA:LM-63-1995"),
                                                ("LM-63-1991", "IESNA91"), ("LM-63-1986", None)])
def test_header_versions(tmp_path, version, first_line):
    text = ies.format_ies([0, 45, 90], [0], [[3, 2, 1]], version=version, keywords={"TEST": "v"})
    assert (text.splitlines()[0] == first_line) if first_line else text.startswith("v\nTILT=NONE")
    path = tmp_path / "v.ies"
    path.write_text(text)
    f = ies.read_ies(path)
    assert f.version == version
    np.testing.assert_array_equal(f.candela, [[3, 2, 1]])


def test_lm63_2019_file(tmp_path):
    """LM-63-2019: the format line IES:LM-63-2019, and the ballast line's second number is the file
    generation type (a code, reported), not a factor: the table is the 2002 file's with the same data."""
    text_2019 = HAND_WRITTEN.replace("IESNA:LM-63-1995", "IES:LM-63-2019").replace("1.0 0.95 60", "1.0 1.10000 60")
    text_2002 = HAND_WRITTEN.replace("IESNA:LM-63-1995", "IESNA:LM-63-2002").replace("1.0 0.95 60", "1.0 1 60")
    (tmp_path / "a.ies").write_text(text_2019)
    (tmp_path / "b.ies").write_text(text_2002)
    f, g = ies.read_ies(tmp_path / "a.ies"), ies.read_ies(tmp_path / "b.ies")
    assert f.version == "LM-63-2019" and g.version == "LM-63-2002"
    assert (f.file_generation_type, f.ballast_lamp_factor, f.ballast_factor, f.input_watts) == (1.1, 1.0, 1.0, 60.0)
    assert g.file_generation_type is None
    np.testing.assert_array_equal(f.photometry().candela, g.photometry().candela)
    np.testing.assert_array_equal(f.photometry().candela[0], 0.5 * np.array([100, 80, 40, 0]))
    info = ies.info_text(tmp_path / "a.ies")
    assert "format:             LM-63-2019" in info and "file generation:    1.10000" in info
    assert "ballast-lamp factor" not in info
    (tmp_path / "c.ies").write_text(HAND_WRITTEN)
    assert "ballast-lamp factor: 0.95 (reported, not applied)" in ies.info_text(tmp_path / "c.ies")
    written = ies.format_ies([0, 90], [0], [[2, 1]], version="LM-63-2019", file_generation_type=1.0001)
    assert written.splitlines()[0] == "IES:LM-63-2019" and "1 1.00010 0" in written


def _angular(case):
    """A function of C with exactly the symmetry of the case (and none more)."""
    return {"rotational": lambda c: 0.0 * c,
            "quadrant": lambda c: np.cos(np.radians(2 * c)) + 0.3 * np.cos(np.radians(4 * c)),
            "bilateral-0-180": lambda c: np.cos(np.radians(c)) + 0.2 * np.cos(np.radians(2 * c)),
            "bilateral-90-270": lambda c: np.sin(np.radians(c)) + 0.2 * np.cos(np.radians(2 * c)),
            "none": lambda c: np.cos(np.radians(c)) + 0.5 * np.sin(np.radians(c))}[case]


SYMMETRY_CASES = [  # (written horizontal angles, symmetry, expected expanded horizontal angles)
    ([0.0], "rotational", [0.0, 360.0]),
    (np.arange(0, 91, 15.0), "quadrant", np.arange(0, 361, 15.0)),
    (np.arange(0, 181, 30.0), "bilateral-0-180", np.arange(0, 361, 30.0)),
    (np.arange(90, 271, 30.0), "bilateral-90-270", np.arange(0, 361, 30.0)),
    (np.arange(0, 361, 45.0), "none", np.arange(0, 361, 45.0)),
    (np.arange(0, 360, 40.0), "none", np.append(np.arange(0, 360, 40.0), 360.0)),   # last 320: wraps to C0
    ([0.0, 22.5, 45, 67.5, 90], "quadrant", np.arange(0, 361, 22.5)),
]


@pytest.mark.parametrize("horizontal,symmetry,expanded", SYMMETRY_CASES)
@pytest.mark.parametrize("vertical", [np.arange(0, 91, 10.0), np.arange(90, 181, 15.0), np.arange(0, 181, 7.5)],
                         ids=["0-90", "90-180", "0-180"])
def test_symmetry_expansion(tmp_path, horizontal, symmetry, expanded, vertical):
    angular = _angular(symmetry)
    formula = lambda g, c: (1.0 + g / 90.0) * (2.0 + angular(c))  # noqa: E731
    path = tmp_path / "s.ies"
    path.write_text(ies.format_ies(vertical, horizontal, ies.sample(formula, vertical, horizontal)))
    f = ies.read_ies(path)
    assert f.symmetry == symmetry
    ph = f.photometry()
    np.testing.assert_allclose(ph.horizontal, expanded)
    np.testing.assert_array_equal(ph.vertical, vertical)
    g, c = np.meshgrid(vertical, ph.horizontal)
    np.testing.assert_allclose(ph.candela, formula(g, c), rtol=1e-5)     # mirrored planes hold the formula
    # outside the file's vertical range nothing is emitted
    outside = {0.0: 120.0, 90.0: 45.0}.get(vertical[0]) if vertical[-1] - vertical[0] < 180 else None
    if outside is not None:
        assert ph.candela_at(outside, 30.0) == 0.0


# ---------------------------------------------------------------------------------------------
# Bad files: file, line and what was expected.

BASE = HAND_WRITTEN.replace("IESNA:LM-63-1995", "IESNA:LM-63-2002").splitlines()   # 14 lines, data from line 6


def _bad(tmp_path, lines):
    path = tmp_path / "bad.ies"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ies.IESError) as err:
        ies.read_ies(path)
    return str(err.value), str(path)


def _with(line_no, text):
    lines = list(BASE)
    lines[line_no - 1] = text
    return lines


MALFORMED = [  # (lines, expected line, words in the message)
    (_with(1, "IESNA:LM-63-2019"), 1, "format line"),
    (_with(2, "TEST hand written"), 2, "[KEYWORD] line or TILT=NONE"),
    (_with(5, "TILT=INCLUDE"), 5, "TILT=INCLUDE"),
    (_with(5, "TILT=lamp.tlt"), 5, "tilt file"),
    (_with(5, "TILT"), 5, "expected TILT=NONE"),
    ([l for l in BASE if not l.startswith("TILT")], 5, "[KEYWORD] line or TILT=NONE"),
    (_with(6, "2 1500 0.5 4 2 3 2"), 6, "photometric type: expected 1 (type C"),
    (_with(6, "2 1500 0.5 4 2 2 2"), 6, "type B"),
    (_with(6, "2 1500 0.5 4 2 1 7"), 6, "units type"),
    (_with(6, "2 1500 0 4 2 1 2"), 6, "candela multiplier: expected a value > 0"),
    (_with(6, "2 0 0.5 4 2 1 2"), 6, "lumens per lamp"),
    (_with(6, "2 1500 0.5 4.5 2 1 2"), 6, "number of vertical angles: expected an integer"),
    (_with(6, "2 1500 0.5 4 1 1 2"), 12, "got more"),                 # counts say 1 plane, the file has 2
    (BASE + ["5 5"], 15, "expected the end of the data after 2 x 4 candela values"),
    (_with(6, "2 1500 0.5 4 3 1 2"), 14, "truncated"),                # counts say 3 planes
    (_with(10, "60 50"), 10, "vertical angles: expected strictly increasing values, got 50 after 60"),
    (_with(11, "90 0"), 11, "horizontal angles: expected strictly increasing"),
    (_with(10, "60 85"), 10, "range 0-90, 90-180 or 0-180"),
    (_with(11, "0 120"), 11, "0 alone (rotational symmetry) or a range"),
    (_with(13, "90 -70"), 13, "candela: expected values >= 0, got -70 at vertical 30, horizontal 90"),
    (_with(12, "100 80 forty 0"), 12, "expected a finite number, got 'forty'"),
    (_with(12, "100 80 nan 0"), 12, "expected a finite number, got 'nan'"),
    (_with(12, "100 80 1e39 0"), 12, "candela value x multiplier (0.5, line 6): expected at most 3.403e+38 "
                                     "(float32), got 5e+38"),          # had given inf / NaN pixels
]


@pytest.mark.parametrize("lines,line,words", MALFORMED)
def test_malformed_files(tmp_path, lines, line, words):
    message, path = _bad(tmp_path, lines)
    assert message.startswith(f"{path}: line {line}: "), message
    assert words in message, message


def test_a_dos_end_of_file_mark_is_read_as_the_end(tmp_path):
    """Old LM-63 files end with DOS's Ctrl-Z (0x1A) after CRLF lines; it had been "got more"."""
    path = tmp_path / "dos.ies"
    path.write_bytes(("\r\n".join(BASE) + "\r\n").encode() + b"\x1a")
    np.testing.assert_array_equal(ies.read_ies(path).candela, ies.parse_ies("\n".join(BASE), "base").candela)


def test_a_90_270_table_without_a_180_plane(tmp_path):
    """Symmetric about C90-C270 with uneven planes 90, 150, 270: C0 and C180 fold onto each other
    between the written 150 and 270 planes, linear in C there (it had raised an AssertionError)."""
    rows = [[100, 50, 0], [200, 80, 0], [300, 90, 0]]
    p = ies.photometry_from_table([0, 45, 90], [90, 150, 270], rows)
    between = 200 + (300 - 200) * (180 - 150) / (270 - 150)
    np.testing.assert_allclose(p.candela_at([0, 0, 0], [0, 180, 360]), between)
    for c in (10.0, 30.0, 60.0, 200.0, 250.0):                       # mirror images about the C90-C270 plane
        np.testing.assert_allclose(p.candela_at(20.0, c), p.candela_at(20.0, 180.0 - c), rtol=1e-12)
    np.testing.assert_allclose(p.candela_at(0.0, [90, 150, 270]), [100, 200, 300])
    path = tmp_path / "b.ies"
    path.write_text(ies.format_ies([0, 45, 90], [90, 150, 270], rows))
    assert main(["light", "info", str(path)]) == 0


def test_a_downlight_needs_no_up(studio, device_module):
    """A goniometric or Warn light aimed straight down with no `up` written: the default +Y cannot
    orient it, so world -Z does (it had been refused for a value the file never wrote); a parallel
    `up` written in the file is still refused."""
    down = gonio(table([0, 45, 90], [0], lambda g, c: 100 * np.cos(np.radians(g))), position=[0, 3, -6],
                 direction=[0, -1, 0])
    sc = make_scene([down, {"type": "warn", "position": [0, 3, -6], "direction": [0, -1, 0]}])
    assert sc.lights[0].up == sc.lights[1].up == (0.0, 0.0, -1.0)
    image = phongcl.shade(sc, studio, device=device_module)
    np.testing.assert_allclose(image, phongcl.reference.shade(sc, studio), atol=1e-4, rtol=1e-4)
    with pytest.raises(SceneError, match=r"lights\[0\]\.up: expected a vector not parallel to direction"):
        make_scene([dict(down, up=[0, 1, 0])])


@pytest.mark.parametrize("keep", range(0, 14))
def test_truncated_files(tmp_path, keep):
    """Every cut, after whole lines or mid-line, is refused with the file's name."""
    lines = BASE[:keep] if keep < 13 else BASE[:13] + ["30"]
    message, path = _bad(tmp_path, lines)
    assert message.startswith(path + ": line ")
    assert any(w in message for w in ("truncated", "reached the end of the file", "empty file")), message


# ---------------------------------------------------------------------------------------------
# Scene keys.

def test_scene_keys_and_defaults(tmp_path):
    (tmp_path / "lights").mkdir()
    ies.write_ies(tmp_path / "lights" / "a.ies", [0, 90], [0], [[10, 0]])
    (tmp_path / "s.toml").write_text("""
format = "phongcl/1"
[gbuffer]
procedural = "studio"
[[lights]]
type = "goniometric"
ies = "lights/a.ies"
[[lights]]
type = "goniometric"
ies = "lights/a.ies"
attenuation = [1, 0, 0]
[[lights]]
type = "goniometric"
distribution = { vertical = [0, 90], horizontal = [0], candela = [[10, 0]] }
[[lights]]
type = "point"
""")
    sc = load_scene(tmp_path / "s.toml")
    a, b, c, point = sc.lights
    assert a.attenuation == (0.0, 0.0, 1.0)          # inverse square by default for this kind only
    assert b.attenuation == (1.0, 0.0, 0.0)
    assert point.attenuation == (1.0, 0.0, 0.0)
    assert a.photometry is b.photometry              # one file, one table
    assert c.photometry is not a.photometry
    tables, offsets = goniometric_tables(sc)
    one = 2 + 2 + 2 * 2                              # 2 vertical, 2 horizontal (0, 360), 2 x 2 candela
    assert tables.size == 2 * one and sorted(offsets.values()) == [0, one]
    np.testing.assert_allclose(tables[:one], [0, math.pi / 2, 0, 2 * math.pi, 10, 0, 10, 0], rtol=1e-6)


@pytest.mark.parametrize("light,words", [
    ({"type": "goniometric"}, "exactly one of ies"),
    ({"type": "goniometric", "ies": "x.ies", "distribution": {"vertical": [0, 90], "candela": [[1, 1]]}},
     "exactly one of ies"),
    ({"type": "goniometric", "ies": "missing.ies"}, "lights[0].ies: expected an existing IES file"),
    ({"type": "goniometric", "exponent": 3}, "lights[0].exponent: no such key"),
    (gonio({"vertical": [0, 90], "horizontal": [0], "candela": [[1, 1, 1]]}), "lights[0].distribution.candela"),
    (gonio({"vertical": [0, 90], "horizontal": [0], "candela": [[1, -1]]}),
     "lights[0].distribution.candela[0][1]: candela: expected values >= 0"),
    (gonio({"vertical": [0, 45, 40, 90], "horizontal": [0], "candela": [[1, 1, 1, 1]]}),
     "lights[0].distribution.vertical[2]"),
    (gonio({"vertical": [0, 90], "horizontal": [0], "candela": [[1, "a"]]}), "lights[0].distribution.candela[0][1]"),
    (gonio({"vertical": [0, 90], "candela": [[1, 1]]}, direction=[0, -1, 0], up=[0, 2, 0]),
     "lights[0].up: expected a vector not parallel to direction"),
])
def test_scene_errors(light, words):
    with pytest.raises(SceneError) as err:
        parse_scene({"gbuffer": {"procedural": "studio"}, "lights": [light]}, "scene.toml")
    assert str(err.value).startswith("scene.toml: ") and words in str(err.value), str(err.value)


def test_scene_error_keeps_the_ies_file_and_line(tmp_path):
    (tmp_path / "bad.ies").write_text("\n".join(_with(13, "90 -70")) + "\n")
    with pytest.raises(SceneError) as err:
        parse_scene({"gbuffer": {"procedural": "studio"}, "lights": [{"type": "goniometric", "ies": "bad.ies"}]},
                    tmp_path / "s.toml")
    message = str(err.value)
    assert f"s.toml: lights[0].ies: {tmp_path / 'bad.ies'}: line 13: candela" in message, message


# ---------------------------------------------------------------------------------------------
# The even grid the fast kernel looks tables up on.

def test_even_steps_closed_forms():
    assert ies.even_steps([0.0, 0.5, 1.0, 2.5, 90.0]) == 180          # common step 0.5 degree
    assert ies.even_steps([0.0, 90.0]) == 1
    assert ies.even_steps([90.0, 120.0, 180.0]) == 3
    assert ies.even_steps([0.0, 22.5, 45.0, 90.0]) == 4
    assert ies.even_steps([0.0, 0.25, 0.3, 90.0]) == 1800              # gcd(2500, 3000) units of 1e-4: 0.05
    assert ies.even_steps([0.0, 100.0 / 3.0, 90.0]) is None            # 33.333...: on no 1e-4 degree grid


@pytest.mark.parametrize("name", ["narrow_spot.ies", "oval_flood.ies", "asymmetric_wash.ies", "inline"])
def test_even_grid_keeps_the_files_interpolant(name):
    """The even grid holds every angle of the file, on its own even steps, and gives the file's own
    bilinear values everywhere: Photometry.candela_at (the reference's lookup) of both tables agree at
    random angles, and at the file's angles. narrow_spot has uneven steps (0.5 degree to 30, then 2.5);
    the inline table (tests/testscenes.py) too (2.5 to 10, then 5, 10, 15, 30)."""
    if name == "inline":
        ph = ts.scene(ts.LIGHTS["goniometric"][:1]).lights[0].photometry
    else:
        ph = ies.read_ies(ROOT / "scenes" / "ies" / name).photometry()
    v, h, cd = ies.even_grid(ph)
    for even, angles in ((v, ph.vertical), (h, ph.horizontal)):
        steps = np.diff(even)
        assert np.allclose(steps, steps[0], rtol=0, atol=1e-9)
        assert np.abs(even[:, None] - angles[None, :]).min(axis=0).max() < 1e-9     # every file angle kept
    assert len(v) > len(ph.vertical) or name != "narrow_spot.ies"
    on_grid = ies.Photometry(vertical=v, horizontal=h, candela=cd)
    rng = np.random.default_rng(7)
    gamma = np.concatenate([rng.uniform(ph.vertical[0], ph.vertical[-1], 20000), ph.vertical])
    c = np.concatenate([rng.uniform(0.0, 360.0, 20000), np.resize(ph.horizontal, ph.vertical.size)])
    np.testing.assert_allclose(on_grid.candela_at(gamma, c), ph.candela_at(gamma, c), rtol=1e-12,
                               atol=1e-12 * ph.peak)


# ---------------------------------------------------------------------------------------------
# Shading: closed forms (spot and point lights), symmetry, orientation, kernel vs reference.

POSE = {"position": [0.6, 3.0, -4.5], "direction": [-0.2, -1.0, -0.5], "up": [0.0, 0.0, -1.0]}


def cos_power_bound(a: float, step_deg: float) -> float:
    """Bilinear (here: linear in gamma) interpolation error of f = cos^a(gamma) on a grid of step h:
    |f - f_h| <= h^2/8 max|f''|, with f'' = a cos^(a-2) ((a-1) sin^2 - cos^2), h in radians."""
    assert a == 1 or a >= 2, "for 1 < a < 2, f'' is unbounded at 90 degrees"
    g = np.linspace(0.0, math.pi / 2, 20001)
    f2 = -np.cos(g) if a == 1 else a * np.cos(g) ** (a - 2) * ((a - 1) * np.sin(g) ** 2 - np.cos(g) ** 2)
    return math.radians(step_deg) ** 2 / 8.0 * float(np.max(np.abs(f2)))


@pytest.mark.parametrize("a", [1.0, 8.0, 30.0])
@pytest.mark.parametrize("engine", ENGINES)
def test_cos_power_file_shades_like_a_spot(device, studio, a, engine):
    """A file sampled from cos^a every 1 degree (0-90, one plane) against a spot light of exponent a,
    cutoff 90: per pixel |gonio - spot| <= B * (a point light's image of the same intensity), with B
    the interpolation bound above (max|f''| = a for a = 1 and a >= 2, so B = h^2 a / 8: a = 8, h = 1 degree:
    B = 3.0e-4; a = 30: 1.1e-3), plus float32 slack."""
    I0, step = 4.0, 1.0
    vertical = np.arange(0.0, 90.0 + step / 2, step)
    cos_a = lambda g, c: np.cos(np.radians(g)) ** a  # noqa: E731
    common = {**POSE, "intensity": I0, "attenuation": [0.2, 0.0, 1.0]}
    g_scene = make_scene([gonio(table(vertical, [0.0], cos_a), **common)])
    spot = {"type": "spot", "exponent": a, "cutoff": 90.0, **{k: v for k, v in common.items() if k != "up"}}
    point = {"type": "point", "position": POSE["position"], "intensity": I0, "attenuation": [0.2, 0.0, 1.0]}
    expected = phongcl.reference.shade(make_scene([spot]), studio)[..., :3].astype(np.float64)
    scale = phongcl.reference.shade(make_scene([point]), studio)[..., :3].astype(np.float64)
    bound = cos_power_bound(a, step) * scale
    kernel = phongcl.shade(g_scene, studio, device=device, engine=engine)[..., :3]
    reference = phongcl.reference.shade(g_scene, studio)[..., :3]
    assert np.all(np.abs(reference - expected) <= bound + 1e-6)
    assert np.all(np.abs(kernel - expected) <= bound + 1e-5 + 1e-5 * expected)
    # the bound is not vacuous: a 15-degree file breaks the 1-degree bound somewhere
    coarse = np.arange(0.0, 90.1, 15.0)
    rough = phongcl.reference.shade(make_scene([gonio(table(coarse, [0.0], cos_a), **common)]), studio)[..., :3]
    assert np.any(np.abs(rough - expected) > bound + 1e-6)


@pytest.mark.parametrize("horizontal", [[0.0], [0.0, 90.0, 180.0, 270.0, 360.0]], ids=["one-plane", "full"])
@pytest.mark.parametrize("engine", ENGINES)
def test_isotropic_file_shades_like_a_point_light(device, studio, close, horizontal, engine):
    """A constant table over 0-180 is a point light of that intensity (exactly, whatever the step)."""
    iso = table(np.arange(0.0, 181.0, 30.0), horizontal, lambda g, c: 7.5 + 0 * g)
    lights = [gonio(iso, **POSE, color=[1.0, 0.8, 0.6], intensity=0.5, attenuation=[1.0, 0.1, 0.3])]
    point = {"type": "point", "position": POSE["position"], "color": [1.0, 0.8, 0.6], "intensity": 3.75,
             "attenuation": [1.0, 0.1, 0.3]}
    expected = phongcl.reference.shade(make_scene([point]), studio)
    close(phongcl.shade(make_scene(lights), studio, device=device, engine=engine), expected)
    np.testing.assert_allclose(phongcl.reference.shade(make_scene(lights), studio), expected, rtol=1e-6, atol=1e-7)


QUADRANT = table(np.arange(0.0, 90.1, 5.0), np.arange(0.0, 90.1, 15.0),
                 lambda g, c: 300 * np.cos(np.radians(g)) ** (2 + 10 * np.sin(np.radians(c)) ** 2))
HALF = table(np.arange(0.0, 90.1, 5.0), np.arange(0.0, 180.1, 15.0),
             lambda g, c: 300 * np.cos(np.radians(g)) ** 2 * (1 + 0.9 * np.sin(np.radians(g)) * np.cos(np.radians(c))))


@pytest.mark.parametrize("distribution,up,symmetric", [
    (QUADRANT, [0.0, 0.0, -1.0], True),     # mirror plane x = 0 is the C0-C180 plane
    (QUADRANT, [1.0, 0.0, 0.0], True),      # ... the C90-C270 plane
    (HALF, [0.0, 0.0, -1.0], True),         # 0-180 file: symmetric about C0-C180 only
    (HALF, [1.0, 0.0, 0.0], False),         # the negative control
])
@pytest.mark.parametrize("engine", ENGINES)
def test_mirror_symmetry(device, studio, distribution, up, symmetric, engine):
    """Studio and camera are mirror-symmetric in x; a light in the x = 0 plane with a distribution
    symmetric about that plane must give an image equal to its mirror (columns reversed)."""
    light = gonio(distribution, position=[0.0, 3.0, -4.0], direction=[0.0, -1.0, -0.5], up=up, intensity=0.01)
    img = phongcl.shade(make_scene([light]), studio, device=device, engine=engine)[..., :3]
    ref = phongcl.reference.shade(make_scene([light]), studio)[..., :3]
    for image in (img, ref):
        err = np.abs(image - image[:, ::-1]).max()
        if symmetric:
            assert err <= 2e-4 * image.max(), err
        else:
            assert err > 0.05 * image.max(), err


@pytest.mark.parametrize("engine", ENGINES)
def test_c90_is_counter_clockwise_seen_from_above(device, studio, engine):
    """Light over the floor aiming straight down, up = -z (C0 toward the wall). Seen from above with
    -z ahead, counter-clockwise 90 degrees is -x: a table lit only around C90 lights the floor at x < 0."""
    wedge = table([0.0, 30.0, 60.0, 90.0], np.arange(0.0, 360.1, 45.0), lambda g, c: np.where(c == 90.0, 100.0, 0.0))
    light = gonio(wedge, position=[0.0, 1.0, -3.0], direction=[0.0, -1.0, 0.0], up=[0.0, 0.0, -1.0])
    sc = make_scene([light])
    from phongcl.reference import goniometric_factor
    L_left = -np.array([[-1.0, -2.0, 0.0]]) / math.sqrt(5)     # toward the light from floor point (-1, -1, -3)
    L_right = -np.array([[1.0, -2.0, 0.0]]) / math.sqrt(5)
    assert goniometric_factor(sc.lights[0], L_left)[0] > 10 and goniometric_factor(sc.lights[0], L_right)[0] == 0
    img = phongcl.shade(sc, studio, device=device, engine=engine)[..., :3].sum(-1)
    w = img.shape[1]
    assert img[:, : w // 2].sum() > 0 and img[:, w // 2:].sum() == 0


@pytest.mark.parametrize("specular,space", [("blinn", "world"), ("phong", "view")])
@pytest.mark.parametrize("engine", ENGINES)
def test_kernel_matches_reference(device, studio, close, specular, space, engine):
    """Several tables (shared, uneven steps, 90-180, 0-360) mixed with other kinds, in world and view space."""
    spot_file = str(ROOT / "scenes" / "ies" / "narrow_spot.ies")
    up_light = table(np.arange(90.0, 180.1, 10.0), [0.0, 90.0], lambda g, c: 50 + 30 * np.cos(np.radians(c)) + 0 * g)
    full = table(np.arange(0.0, 180.1, 10.0), np.arange(0.0, 360.1, 30.0),
                 lambda g, c: 40 * (1.2 + np.sin(np.radians(g + c))) * (1 + 0 * g))
    lights = [
        {"type": "goniometric", "ies": spot_file, "position": [0.0, 4.0, -5.0], "direction": [0, -4, -1],
         "intensity": 0.01},
        {"type": "goniometric", "ies": spot_file, "position": [-2.0, 2.0, -7.0], "direction": [1, -0.5, -0.5],
         "color": [0.3, 0.5, 1.0], "intensity": 0.004},
        {"type": "point", "position": [2.0, 1.0, -3.0], "intensity": 0.5, "attenuation": [1, 0, 0.3]},
        gonio(up_light, position=[1.5, -0.5, -8.0], direction=[0, 1, 0], up=[1, 0, 0], intensity=0.02,
              attenuation=[0.5, 0.0, 1.0]),
        gonio(full, position=[-1.0, 2.0, -4.0], direction=[0.3, -1, -0.6], up=[0, 1, 0], intensity=0.02,
              color=[1.0, 0.7, 0.4]),
        {"type": "spot", "position": [0, 3, -3], "direction": [0, -1, -1], "exponent": 4, "cutoff": 40,
         "intensity": 0.5},
    ]
    sc = make_scene(lights, specular=specular)
    assert len({id(l.photometry) for l in sc.lights if l.type == "goniometric"}) == 3
    gb = studio
    if space == "view":
        view_from_world = np.linalg.inv(sc.camera.world_from_camera())
        gb = finalize(studio.position @ view_from_world[:3, :3].T + view_from_world[:3, 3],
                      studio.normal @ view_from_world[:3, :3].T, space="view", alpha=studio.alpha, matid=studio.matid)
    expected = phongcl.reference.shade(sc, studio)
    assert expected[..., :3].max() > 0.2
    close(phongcl.shade(sc, gb, device=device, engine=engine), expected)


@pytest.mark.parametrize("engine", ENGINES)
def test_shipped_scene(device, close, engine):
    sc = load_scene(ROOT / "scenes" / "goniometric.toml")
    kinds = {l.type for l in sc.lights}
    assert kinds == {"goniometric"} and len({id(l.photometry) for l in sc.lights}) == 2
    gb = phongcl.procedural("studio", *SIZE, sc.camera, device=device)
    close(phongcl.shade(sc, gb, device=device, engine=engine), phongcl.reference.shade(sc, gb))


def test_shipped_files_follow_their_formulas():
    spec = importlib.util.spec_from_file_location("make_ies", ROOT / "scenes" / "ies" / "make_ies.py")
    make_ies = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_ies)
    for name, (formula, vertical, horizontal, version, _) in make_ies.FILES.items():
        f = ies.read_ies(ROOT / "scenes" / "ies" / name)
        assert f.version == version
        np.testing.assert_allclose(f.candela, ies.sample(formula, vertical, horizontal), rtol=1e-5, atol=1e-3)


# ---------------------------------------------------------------------------------------------
# Beam and field angles, flux, the CLI.

@pytest.mark.parametrize("a", [4.0, 40.0])
def test_beam_field_angles_and_flux_of_cos_power(tmp_path, a):
    """cos^a: beam 2 acos(0.5^(1/a)), field 2 acos(0.1^(1/a)), flux 2 pi I0 / (a + 1). With a 0.25 degree
    step the interpolation error (< 1e-4 of the peak) moves the angles by < 0.05 degree."""
    vertical = np.arange(0.0, 90.01, 0.25)
    ies.write_ies(tmp_path / "c.ies", vertical, [0.0], ies.sample(lambda g, c: 500 * np.cos(np.radians(g)) ** a,
                                                                   vertical, [0.0]))
    s = ies.summary(ies.read_ies(tmp_path / "c.ies"))
    for plane in ("C0-C180", "C90-C270"):
        assert s["beam"][plane] == pytest.approx(2 * math.degrees(math.acos(0.5 ** (1 / a))), abs=0.05)
        assert s["field"][plane] == pytest.approx(2 * math.degrees(math.acos(0.1 ** (1 / a))), abs=0.05)
    assert s["flux_lm"] == pytest.approx(2 * math.pi * 500 / (a + 1), rel=1e-3)
    assert s["peak_cd"] == 500 and s["symmetry"] == "rotational"


def test_isotropic_flux_and_no_beam(tmp_path):
    ies.write_ies(tmp_path / "i.ies", np.arange(0, 181, 5.0), [0.0], np.full((1, 37), 2.0))
    s = ies.summary(ies.read_ies(tmp_path / "i.ies"))
    assert s["flux_lm"] == pytest.approx(4 * math.pi * 2.0, rel=1e-12)      # exact for a constant
    assert s["beam"]["C0-C180"] is None


@pytest.mark.parametrize("vertical,candela,flux", [
    ([0.0, 90.0, 180.0], [1.0, 1.0, 1.0], 4 * math.pi),                  # 1 cd everywhere, at 90-degree steps
    # I = 100 gamma / (pi / 2) on [0, 90]: 2 pi * 100 (2 / pi) [sin g - g cos g] from 0 to pi/2 = 400 lm
    ([0.0, 90.0], [0.0, 100.0], 400.0),
    ([0.0, 45.0, 90.0], [0.0, 50.0, 100.0], 400.0),
])
def test_flux_is_that_of_the_interpolated_table(tmp_path, vertical, candela, flux):
    """Closed forms for coarse tables, where the trapezoid rule on the table's angles is far off
    (pi^2 instead of 4 pi for the first)."""
    ies.write_ies(tmp_path / "t.ies", np.array(vertical), [0.0], np.array([candela]))
    assert ies.summary(ies.read_ies(tmp_path / "t.ies"))["flux_lm"] == pytest.approx(flux, rel=1e-12)


def test_cli_light_info_and_plot(tmp_path, capsys):
    src = ROOT / "scenes" / "ies" / "oval_flood.ies"
    assert main(["light", "info", str(src)]) == 0
    out = capsys.readouterr().out
    assert "0-90: symmetric" in out and "peak:               600 cd" in out
    # closed forms of the oval flood (cos^4 in C0-C180, cos^30 in C90-C270), within the 2.5-degree table
    assert "beam angle (50%):   C0-C180 65." in out and "C90-C270 24." in out
    assert "even grid:          37 x 37 angles, steps 2.5 x 10 deg (expanded C): the fast kernel" in out
    # steps of 0.5 degree to 30, 2.5 beyond, one plane: on the 0.5-degree grid, C0 and C360
    assert main(["light", "info", str(ROOT / "scenes" / "ies" / "narrow_spot.ies")]) == 0
    assert "even grid:          181 x 2 angles, steps 0.5 x 360 deg" in capsys.readouterr().out
    pytest.importorskip("matplotlib")
    png = tmp_path / "polar.png"
    assert main(["light", "plot", str(src), "-o", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import OpenImageIO as oiio
    spec = oiio.ImageInput.open(str(png)).spec()
    assert spec.width > 200 and spec.height > 200


def test_cli_errors(tmp_path, capsys):
    bad = tmp_path / "bad.ies"
    bad.write_text("\n".join(_with(6, "2 1500 0.5 4 2 3 2")) + "\n")
    assert main(["light", "info", str(bad)]) == 2
    assert f"{bad}: line 6: photometric type" in capsys.readouterr().err
    good = tmp_path / "good.ies"
    good.write_text(HAND_WRITTEN)
    before = good.read_bytes()
    assert main(["light", "plot", str(good), "-o", str(good)]) == 2
    assert "refusing to overwrite" in capsys.readouterr().err and good.read_bytes() == before
    assert main(["light", "plot", str(bad), "-o", str(tmp_path / "x.png")]) == 2
    assert not (tmp_path / "x.png").exists() and not list(tmp_path.glob(".x-*"))


def test_a_utf8_bom_is_not_header_text(tmp_path):
    """A UTF-8 BOM before the format line (some exporters write one) had hidden it: the file read as
    LM-63-1986 with the format line in its keywords."""
    text = ies.format_ies([0, 45, 90], [0], [[3, 2, 1]], version="LM-63-2002", keywords={"TEST": "v"})
    path = tmp_path / "bom.ies"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode("ascii"))
    f = ies.read_ies(path)
    assert f.version == "LM-63-2002"
    np.testing.assert_array_equal(f.candela, [[3, 2, 1]])
