"""IES LM-63 photometric files (type C): read, check, expand symmetry, write, summarise and plot.

The photometric frame (type C, as in LM-63): the vertical angle gamma is measured from the nadir,
the luminaire's photometric axis (a scene light's `direction`): gamma = 0 along the axis, 90
sideways, 180 straight back. The horizontal angle C turns about the axis from the C0 half-plane,
which points toward the light's `up`; C90 is C0 turned 90 degrees counter-clockwise as seen from
above the luminaire (looking along the axis). With the axis a and e0 = `up` made orthogonal to it,
e90 = e0 x a. Angles are degrees in files and in the arrays here.

Supported: format lines IES:LM-63-2019, IESNA:LM-63-2002, IESNA:LM-63-1995, IESNA91 and none (1986)
(the second number of the ballast line is the ballast-lamp photometric factor up to LM-63-1995, "future
use" in 2002 and the file generation type in 2019, a code such as 1.00001: read and reported, never
applied as a factor); TILT=NONE
(TILT=INCLUDE and tilt files are refused: their factors depend on how the lamp is mounted);
photometric type C only. Horizontal symmetry: a single plane C0 (rotationally symmetric), 0-90
(symmetric about both the C0-C180 and the C90-C270 planes), 0-180 (about the C0-C180 plane), 90-270
(about the C90-C270 plane), 0-360 (none; a last angle in (180, 360) wraps to C0). Vertical ranges
0-90, 90-180 and 0-180; outside its vertical range a file emits nothing (a 0-90 file has no uplight).

A light uses a Photometry: the candela grid times the file's candela multiplier (the ballast factor
is reported, not applied), expanded to horizontal angles 0..360 inclusive (C360 = C0), sampled with
bilinear interpolation in (gamma, C).
"""
from __future__ import annotations

import math
import re
import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .images import OutputError, atomic_write, output_folder
from .scene import FLOAT32_MAX                   # the kernels hold candela tables as float32

VERSIONS = {"IES:LM-63-2019": "LM-63-2019", "IESNA:LM-63-2002": "LM-63-2002", "IESNA:LM-63-1995": "LM-63-1995",
            "IESNA91": "LM-63-1991"}
FORMAT_LINES = {version: line for line, version in VERSIONS.items()}
PHOTOMETRIC_TYPES = {1: "C", 2: "B", 3: "A"}
UNITS = {1: "feet", 2: "metres"}
SYMMETRIES = {
    "rotational": "rotationally symmetric (single plane C0)",
    "quadrant": "0-90: symmetric about the C0-C180 and C90-C270 planes",
    "bilateral-0-180": "0-180: symmetric about the C0-C180 plane",
    "bilateral-90-270": "90-270: symmetric about the C90-C270 plane",
    "none": "0-360: no symmetry",
}
_ANGLE_TOL = 1e-6  # degrees: angles this close are the same angle (mirrored values like 180 - 22.5)


class IESError(ValueError):
    """Bad photometric input: the message names the file, the line (or key) and what was expected."""


# ---------------------------------------------------------------------------------------------
# The expanded table a light uses.

@dataclass(frozen=True, eq=False)
class Photometry:
    """Candela over (gamma, C), C expanded to 0..360 inclusive. Compared by identity: lights that
    share one Photometry share one device table."""
    vertical: np.ndarray      # (n_v,) degrees, strictly increasing, within [0, 180]
    horizontal: np.ndarray    # (n_h,) degrees, strictly increasing, 0 .. 360
    candela: np.ndarray       # (n_h, n_v) cd, multiplier applied; candela[h, v] at (vertical[v], horizontal[h])
    symmetry: str = "none"    # a key of SYMMETRIES: how the file's planes were expanded
    source: str = "<table>"

    def __post_init__(self):
        # read-only copies: the even grid and the device table are cached per Photometry, so a table
        # changed in place would shade with the fast kernel's stale copy
        for name in ("vertical", "horizontal", "candela"):
            a = np.array(getattr(self, name), np.float64)
            a.flags.writeable = False
            object.__setattr__(self, name, a)

    @property
    def peak(self) -> float:
        return float(self.candela.max())

    def candela_at(self, gamma, c) -> np.ndarray:
        """Bilinear interpolation at vertical angles gamma and horizontal angles c (degrees, any C,
        wrapped into [0, 360)); 0 outside the vertical range."""
        gamma = np.asarray(gamma, np.float64)
        c = np.mod(np.asarray(c, np.float64), 360.0)
        gamma, c = np.broadcast_arrays(gamma, c)
        v, h = self.vertical, self.horizontal
        i = np.clip(np.searchsorted(v, gamma, side="right") - 1, 0, len(v) - 2)
        j = np.clip(np.searchsorted(h, c, side="right") - 1, 0, len(h) - 2)
        tv = np.clip((gamma - v[i]) / (v[i + 1] - v[i]), 0.0, 1.0)
        th = np.clip((c - h[j]) / (h[j + 1] - h[j]), 0.0, 1.0)
        cd = self.candela
        low = cd[j, i] * (1 - tv) + cd[j, i + 1] * tv
        high = cd[j + 1, i] * (1 - tv) + cd[j + 1, i + 1] * tv
        value = low * (1 - th) + high * th
        return np.where((gamma >= v[0]) & (gamma <= v[-1]), value, 0.0)

    def flux(self) -> float:
        """Luminous flux, lm: the integral of I(gamma, C) sin(gamma) dgamma dC over the sphere, exact
        for the bilinear interpolant that candela_at (and the kernels) give. Per C row, I is linear in
        gamma on each interval [g0, g1], I = p + q gamma, whose integral against sin(gamma) is
        p (cos g0 - cos g1) + q [sin(gamma) - gamma cos(gamma)] from g0 to g1; between rows I is
        linear in C, so the trapezoid rule over C is exact. (The trapezoid rule on the table's own
        angles instead is coarse for coarse tables: pi^2 instead of 4 pi for 1 cd at 0, 90, 180.)"""
        g = np.radians(np.asarray(self.vertical, np.float64))
        g0, g1 = g[:-1], g[1:]
        i0, i1 = self.candela[:, :-1], self.candela[:, 1:]
        q = (i1 - i0) / (g1 - g0)
        p = i0 - q * g0
        antiderivative = lambda x: np.sin(x) - x * np.cos(x)                       # noqa: E731, of x sin(x)
        over_gamma = (p * (np.cos(g0) - np.cos(g1)) + q * (antiderivative(g1) - antiderivative(g0))).sum(axis=1)
        return float(np.trapezoid(over_gamma, np.radians(self.horizontal)))

    def device_table(self) -> np.ndarray:
        """float32 table for kernels/goniometric.h: n_v vertical angles (radians), n_h horizontal
        angles (radians), then the candela grid row by row (n_h rows of n_v values)."""
        return np.concatenate([np.radians(self.vertical), np.radians(self.horizontal),
                               self.candela.reshape(-1)]).astype(np.float32)


# ---------------------------------------------------------------------------------------------
# The table on an even grid (what the fast kernel looks up).

EVEN_GRID_UNIT = 1e-4         # degrees: an even grid's step is a multiple of this
EVEN_GRID_MAX_CELLS = 1 << 20  # most cells of one even grid (16 MiB of float4 corners on the device)


def even_steps(angles) -> int | None:
    """How many equal steps from the first to the last of `angles` (degrees, ascending) put every one
    of them on a grid point (to 1e-6 degree): the span over the angles' greatest common step, in units
    of EVEN_GRID_UNIT degrees. None when they have no such step (angles off the 1e-4 degree grid)."""
    offsets = np.asarray(angles, np.float64) - float(angles[0])
    units = np.round(offsets / EVEN_GRID_UNIT)
    if np.abs(units * EVEN_GRID_UNIT - offsets).max() > 1e-6:
        return None
    units = units.astype(np.int64)
    return int(units[-1] // np.gcd.reduce(units[1:]))


_EVEN_GRIDS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()    # Photometry -> its even_grid


def even_grid(photometry: "Photometry") -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """`_even_grid`, once per Photometry (lights that share a file share one; ~2 ms for a 1-degree
    full table, asked for by the engine choice and by the packing of every light). The arrays are
    shared between callers: read them, do not modify them."""
    if photometry not in _EVEN_GRIDS:
        _EVEN_GRIDS[photometry] = _even_grid(photometry)
    return _EVEN_GRIDS[photometry]


def _even_grid(photometry: "Photometry") -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The table on an even grid of both angles that keeps every angle of the file: (vertical,
    horizontal, candela) as Photometry holds them (degrees; candela (n_h, n_v)), or None when the
    angles have no common step or the grid would exceed EVEN_GRID_MAX_CELLS cells.

    The added angles get the file's own bilinear values (linear along each axis in turn), so the
    bilinear interpolant of the even grid is the file's, exactly: within a cell of the file, bilinear
    is linear along each axis, and cutting a cell along a line where it takes its own values changes
    nothing. (IES files often use uneven steps, finer near the beam: 0.5 degree up to 30, 2.5 beyond.)
    The fast shading kernel (phongcl.fast) looks tables up on this grid: a cell by one multiply."""
    v, h = photometry.vertical, photometry.horizontal
    m_v, m_h = even_steps(v), even_steps(h)
    if m_v is None or m_h is None or m_v * m_h > EVEN_GRID_MAX_CELLS:
        return None
    v_even = np.linspace(v[0], v[-1], m_v + 1)
    h_even = np.linspace(h[0], h[-1], m_h + 1)
    along_v = np.stack([np.interp(v_even, v, row) for row in photometry.candela])           # (n_h, m_v + 1)
    candela = np.stack([np.interp(h_even, h, column) for column in along_v.T], axis=1)      # (m_h + 1, m_v + 1)
    return v_even, h_even, candela


# ---------------------------------------------------------------------------------------------
# Checking and expanding a table (shared by the file parser and inline scene distributions).

Locate = Callable[[str, object], str]   # (part, index) -> "line 12" or "lights[0].distribution.vertical[3]"


def _fail(source: str, where: str, message: str) -> None:
    raise IESError(f"{source}: {where}: {message}")


def check_table(vertical, horizontal, candela, *, source: str, locate: Locate) -> str:
    """Validate angles and candela of a type C table as written (before expansion); returns the
    symmetry key. `candela` is (n_h, n_v)."""
    for part, angles in (("vertical", vertical), ("horizontal", horizontal)):
        for k in range(1, len(angles)):
            if not angles[k] > angles[k - 1]:
                _fail(source, locate(part, k), f"{part} angles: expected strictly increasing values, "
                                               f"got {angles[k]:g} after {angles[k - 1]:g}")
    v0, v1 = vertical[0], vertical[-1]
    if len(vertical) < 2 or (v0, v1) not in ((0, 90), (90, 180), (0, 180)):
        _fail(source, locate("vertical", len(vertical) - 1),
              f"vertical angles: expected a range 0-90, 90-180 or 0-180 degrees (type C), got {v0:g}-{v1:g}")
    h0, h1 = horizontal[0], horizontal[-1]
    if len(horizontal) == 1 and h0 == 0:
        symmetry = "rotational"
    elif h0 == 0 and h1 == 90:
        symmetry = "quadrant"
    elif h0 == 0 and h1 == 180:
        symmetry = "bilateral-0-180"
    elif h0 == 90 and h1 == 270:
        symmetry = "bilateral-90-270"
    elif h0 == 0 and 180 < h1 <= 360:
        symmetry = "none"
    else:
        _fail(source, locate("horizontal", len(horizontal) - 1),
              "horizontal angles: expected 0 alone (rotational symmetry) or a range 0-90, 0-180, 90-270 "
              f"or 0-360 degrees, got {h0:g}-{h1:g}")
    candela = np.asarray(candela, np.float64)
    negative = np.argwhere(~(candela >= 0))
    if negative.size:
        h, v = negative[0]
        _fail(source, locate("candela", (int(h), int(v))),
              f"candela: expected values >= 0, got {candela[h, v]:g} at vertical {vertical[v]:g}, "
              f"horizontal {horizontal[h]:g} degrees")
    return symmetry


def _fold(c: np.ndarray, symmetry: str, last: float) -> np.ndarray:
    """The horizontal angle of the written table that carries the value at C (0 <= C <= 360)."""
    c = np.asarray(c, np.float64)
    if symmetry == "rotational":
        return np.zeros_like(c)
    if symmetry == "quadrant":
        c = np.where(c > 180, 360 - c, c)
        return np.where(c > 90, 180 - c, c)
    if symmetry == "bilateral-0-180":
        return np.where(c > 180, 360 - c, c)
    if symmetry == "bilateral-90-270":
        return np.where(c < 90, 180 - c, np.where(c > 270, 540 - c, c))
    return np.where(c > last + _ANGLE_TOL, 0.0, c)     # 0-360; beyond the last plane: C360 = C0


def expand(vertical, horizontal, candela, *, symmetry: str, source: str = "<table>") -> Photometry:
    """The full 0..360 table of a checked one: every written plane and its mirror images."""
    v = np.asarray(vertical, np.float64)
    h = np.asarray(horizontal, np.float64)
    cd = np.asarray(candela, np.float64).reshape(len(h), len(v))
    images = {"rotational": [], "quadrant": [h, 180 - h, 180 + h, 360 - h], "bilateral-0-180": [h, 360 - h],
              "bilateral-90-270": [h, np.mod(180 - h, 360)], "none": [h]}[symmetry]
    full = np.sort(np.concatenate(images + [np.array([0.0, 360.0])]))
    full = full[np.concatenate([[True], np.diff(full) > _ANGLE_TOL])]
    full[-1] = 360.0
    src = _fold(full, symmetry, h[-1])
    # each plane's values: the written plane its angle folds to, or where it folds between two written
    # planes (C0 and C360 of a 90-270 table without a C180 plane), linear in C between them, as the
    # lookup interpolates between planes everywhere else
    nearest = np.abs(src[:, None] - h[None, :]).argmin(axis=1)
    below = np.clip(np.searchsorted(h, src, side="right") - 1, 0, len(h) - 1)
    above = np.minimum(below + 1, len(h) - 1)
    span = h[above] - h[below]
    t = np.clip((src - h[below]) / np.where(span > 0, span, 1.0), 0.0, 1.0)[:, None]
    between = cd[below] * (1.0 - t) + cd[above] * t
    written = (np.abs(h[nearest] - src) <= 1e-4)[:, None]
    return Photometry(vertical=v, horizontal=full, candela=np.where(written, cd[nearest], between),
                      symmetry=symmetry, source=source)


def photometry_from_table(vertical, horizontal, candela, *, source: str = "<table>",
                          where: str = "distribution") -> Photometry:
    """A Photometry from an inline table (a scene's `distribution`): candela[h][v] as in a file,
    one row per horizontal angle. Errors name `where` and the index."""
    vertical = [float(x) for x in vertical]
    horizontal = [float(x) for x in horizontal]
    if not vertical or not horizontal:
        _fail(source, where, "expected non-empty vertical and horizontal angle lists")
    rows = list(candela)
    if len(rows) != len(horizontal) or any(len(r) != len(vertical) for r in rows):
        lengths = ", ".join(str(len(r)) for r in rows)
        _fail(source, f"{where}.candela", f"expected {len(horizontal)} row(s) (one per horizontal angle) of "
                                         f"{len(vertical)} values (one per vertical angle), got {len(rows)} row(s) "
                                         f"of {lengths} values")

    def locate(part, index):
        if part == "candela":
            return f"{where}.candela[{index[0]}][{index[1]}]"
        return f"{where}.{part}[{index}]"

    symmetry = check_table(vertical, horizontal, rows, source=source, locate=locate)
    return expand(vertical, horizontal, rows, symmetry=symmetry, source=source)


# ---------------------------------------------------------------------------------------------
# The file format.

@dataclass(frozen=True, eq=False)
class IESFile:
    """An LM-63 file as written (angles in degrees, candela before the multiplier)."""
    source: str
    version: str                      # "LM-63-2019", "LM-63-2002", "LM-63-1995", "LM-63-1991" or "LM-63-1986"
    keywords: dict                    # "TEST" -> text, in file order; [MORE] lines joined with newlines
    n_lamps: int
    lumens_per_lamp: float            # -1: absolute photometry
    candela_multiplier: float
    photometric_type: int             # 1 = C (the only one accepted)
    units: int                        # 1 feet, 2 metres: for the luminous opening only
    width: float
    length: float
    height: float
    ballast_factor: float
    ballast_lamp_factor: float        # "future use" in LM-63-2002; 1.0 in LM-63-2019 (no such field)
    input_watts: float
    vertical: np.ndarray
    horizontal: np.ndarray
    candela: np.ndarray               # (n_h, n_v)
    symmetry: str = "none"
    file_generation_type: float | None = None   # LM-63-2019 only: the code in the ballast line's second field
    _photometry: list = field(default_factory=list, repr=False)

    def photometry(self) -> Photometry:
        """The expanded table, candela times the multiplier (computed once)."""
        if not self._photometry:
            self._photometry.append(expand(self.vertical, self.horizontal, self.candela * self.candela_multiplier,
                                           symmetry=self.symmetry, source=self.source))
        return self._photometry[0]


class _Numbers:
    """The numbers after the TILT line, each with its line number, read in order."""

    def __init__(self, source: str, lines: list[str], first_line: int):
        self.source = source
        self.tokens: list[tuple[str, int]] = []
        for n, line in enumerate(lines, start=first_line):
            # separators: whitespace, commas, and DOS's end-of-file mark (Ctrl-Z) that old files end with
            self.tokens += [(tok, n) for tok in re.split(r"[\s,\x1a]+", line.strip()) if tok]
        self.pos = 0
        self.last_line = first_line + len(lines) - 1

    def take(self, what: str) -> tuple[float, int]:
        if self.pos >= len(self.tokens):
            _fail(self.source, f"line {self.last_line}", f"{what}: expected a number, reached the end of the "
                                                         "file (truncated?)")
        tok, line = self.tokens[self.pos]
        self.pos += 1
        try:
            value = float(tok)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            _fail(self.source, f"line {line}", f"{what}: expected a finite number, got {tok!r}")
        return value, line

    def integer(self, what: str, low: int = 1) -> tuple[int, int]:
        value, line = self.take(what)
        if not value.is_integer() or value < low:
            _fail(self.source, f"line {line}", f"{what}: expected an integer >= {low}, got {value:g}")
        return int(value), line

    def many(self, n: int, what: str, counted_at: int) -> tuple[np.ndarray, list[int]]:
        left = len(self.tokens) - self.pos
        if left < n:
            _fail(self.source, f"line {self.last_line}",
                  f"{what}: expected {n} numbers (the count given on line {counted_at}), the file ends after "
                  f"{max(left, 0)} (truncated?)")
        values, lines = zip(*(self.take(what) for _ in range(n)))
        return np.array(values, np.float64), list(lines)


def parse_ies(text: str, source: str = "<ies>") -> IESFile:
    """Parse LM-63 text; raises IESError naming `source`, the line and what was expected."""
    lines = text.lstrip("\ufeff").splitlines()
    if not lines or not any(l.strip() for l in lines):
        _fail(source, "line 1", "expected an IES LM-63 file, got an empty file")
    first = lines[0].strip()
    keywords: dict[str, str] = {}
    if first.upper() in VERSIONS:
        version, start = VERSIONS[first.upper()], 1
    elif first.upper().startswith(("IESNA", "IES:")):
        _fail(source, "line 1", "expected a format line IES:LM-63-2019, IESNA:LM-63-2002, IESNA:LM-63-1995 or IESNA91, "
                                f"got {first!r}")
    else:
        version, start = "LM-63-1986", 0          # no format line: free label lines up to TILT=
    last_key = None
    tilt_line = None
    for n in range(start, len(lines)):
        line = lines[n].strip()
        if line.upper().startswith("TILT"):
            tilt_line = n
            break
        if not line:
            continue
        if version == "LM-63-1986":
            keywords.setdefault("LABEL", "")
            keywords["LABEL"] = (keywords["LABEL"] + "\n" + line).strip()
            continue
        match = re.fullmatch(r"\[([A-Za-z0-9_\-]+)\]\s*(.*)", line)
        if not match:
            _fail(source, f"line {n + 1}", f"header: expected a [KEYWORD] line or TILT=NONE, got {line!r}")
        key, value = match.group(1).upper(), match.group(2)
        if key == "MORE" and last_key is not None:
            keywords[last_key] += "\n" + value
        else:
            keywords[key] = (keywords[key] + "\n" + value) if key in keywords else value
            last_key = key
    if tilt_line is None:
        _fail(source, f"line {len(lines)}", "header: expected a TILT= line (TILT=NONE) before the photometric "
                                            "data, reached the end of the file")
    tilt_text = lines[tilt_line].strip()
    match = re.fullmatch(r"TILT\s*=\s*(.*)", tilt_text, flags=re.IGNORECASE)
    tilt = match.group(1).strip() if match else ""
    if not match or not tilt:
        _fail(source, f"line {tilt_line + 1}", f"header: expected TILT=NONE, got {tilt_text!r}")
    if tilt.upper() != "NONE":
        what = "TILT=INCLUDE (tilt data in the file)" if tilt.upper() == "INCLUDE" else f"a tilt file ({tilt})"
        _fail(source, f"line {tilt_line + 1}", f"{what} is not supported: expected TILT=NONE (lamp-tilt factors "
                                               "depend on how the lamp is mounted; export the file with TILT=NONE)")

    nums = _Numbers(source, lines[tilt_line + 1:], tilt_line + 2)
    n_lamps, _ = nums.integer("number of lamps")
    lumens, line = nums.take("lumens per lamp")
    if not (lumens > 0 or lumens == -1):
        _fail(source, f"line {line}", f"lumens per lamp: expected a value > 0, or -1 (absolute photometry), got {lumens:g}")
    multiplier, multiplier_line = nums.take("candela multiplier")
    if not multiplier > 0:
        _fail(source, f"line {multiplier_line}", f"candela multiplier: expected a value > 0, got {multiplier:g}")
    n_vertical, counts_line = nums.integer("number of vertical angles", low=2)
    n_horizontal, _ = nums.integer("number of horizontal angles")
    ptype, line = nums.integer("photometric type")
    if ptype != 1:
        name = f" (type {PHOTOMETRIC_TYPES[ptype]})" if ptype in PHOTOMETRIC_TYPES else ""
        _fail(source, f"line {line}", f"photometric type: expected 1 (type C; types A and B are not supported), "
                                      f"got {ptype}{name}")
    units, line = nums.integer("units type")
    if units not in UNITS:
        _fail(source, f"line {line}", f"units type: expected 1 (feet) or 2 (metres), got {units}")
    width, _ = nums.take("luminous width")
    length, _ = nums.take("luminous length")
    height, _ = nums.take("luminous height")
    ballast, line = nums.take("ballast factor")
    if not ballast > 0:
        _fail(source, f"line {line}", f"ballast factor: expected a value > 0, got {ballast:g}")
    field_2 = {"LM-63-2019": "file generation type", "LM-63-2002": "future use"}.get(version,
                                                                                   "ballast-lamp photometric factor")
    ballast_lamp, _ = nums.take(field_2)
    generation = None
    if version == "LM-63-2019":               # a code, not a factor: kept as written, not checked
        generation, ballast_lamp = ballast_lamp, 1.0
    watts, _ = nums.take("input watts")
    vertical, v_lines = nums.many(n_vertical, "vertical angles", counts_line)
    horizontal, h_lines = nums.many(n_horizontal, "horizontal angles", counts_line)
    candela, c_lines = nums.many(n_vertical * n_horizontal, f"candela values ({n_horizontal} x {n_vertical})",
                                 counts_line)
    if nums.pos < len(nums.tokens):
        tok, line = nums.tokens[nums.pos]
        _fail(source, f"line {line}", f"expected the end of the data after {n_horizontal} x {n_vertical} candela "
                                      f"values (the counts on line {counts_line}), got more: {tok!r}")
    candela = candela.reshape(n_horizontal, n_vertical)
    line_of = {"vertical": lambda k: v_lines[k], "horizontal": lambda k: h_lines[k],
               "candela": lambda hv: c_lines[hv[0] * n_vertical + hv[1]]}
    symmetry = check_table(vertical, horizontal, candela, source=source,
                           locate=lambda part, index: f"line {line_of[part](index)}")
    top = int(np.argmax(candela))
    if candela.flat[top] * multiplier > FLOAT32_MAX:     # the kernels' tables are float32
        _fail(source, f"line {c_lines[top]}", f"candela value x multiplier ({multiplier:g}, line {multiplier_line}): "
                                              f"expected at most {FLOAT32_MAX:.4g} (float32), got "
                                              f"{candela.flat[top] * multiplier:g}")
    return IESFile(source=source, version=version, keywords=keywords, n_lamps=n_lamps, lumens_per_lamp=lumens,
                   candela_multiplier=multiplier, photometric_type=ptype, units=units, width=width, length=length,
                   height=height, ballast_factor=ballast, ballast_lamp_factor=ballast_lamp, input_watts=watts,
                   vertical=vertical, horizontal=horizontal, candela=candela, symmetry=symmetry,
                   file_generation_type=generation)


def read_ies(path: str | Path) -> IESFile:
    """Read and check an LM-63 file."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise IESError(f"{path}: cannot read the photometric file: {exc.strerror or exc}") from None
    raw = raw.removeprefix(b"\xef\xbb\xbf")           # a UTF-8 BOM (some exporters write one) is no header text
    return parse_ies(raw.decode("latin-1"), str(path))   # LM-63 is ASCII; latin-1 never fails


# ---------------------------------------------------------------------------------------------
# Writing (the project's own files are generated from formulas: scenes/ies/make_ies.py).

def sample(intensity: Callable, vertical, horizontal) -> np.ndarray:
    """candela[h, v] = intensity(gamma, C) on a grid (degrees; the function broadcasts)."""
    g, c = np.meshgrid(np.asarray(vertical, np.float64), np.asarray(horizontal, np.float64))
    return np.broadcast_to(np.asarray(intensity(g, c), np.float64), g.shape).copy()


def _numbers(values, per_line: int = 10) -> list[str]:
    values = [f"{v:.6g}" for v in values]
    return [" ".join(values[k:k + per_line]) for k in range(0, len(values), per_line)]


def format_ies(vertical, horizontal, candela, *, keywords: dict | None = None, version: str = "LM-63-2002",
               n_lamps: int = 1, lumens_per_lamp: float = -1.0, multiplier: float = 1.0, units: int = 2,
               dimensions=(0.0, 0.0, 0.0), ballast_factor: float = 1.0, input_watts: float = 0.0,
               file_generation_type: float = 1.00001) -> str:
    """LM-63 text for a type C table: candela[h][v], one row per horizontal angle (not checked
    here, so tests can write bad files; read it back with parse_ies to check). The ballast line's
    second number is `file_generation_type` for LM-63-2019, else 1."""
    lines = [FORMAT_LINES[version]] if version in FORMAT_LINES else []
    for key, value in (keywords or {"TEST": "generated by phongcl"}).items():
        lines.append(f"[{key}] {value}" if version in FORMAT_LINES else str(value))
    candela = np.asarray(candela, np.float64).reshape(len(horizontal), len(vertical))
    lines.append("TILT=NONE")
    lines.append(f"{n_lamps} {lumens_per_lamp:g} {multiplier:g} {len(vertical)} {len(horizontal)} 1 {units} "
                 + " ".join(f"{d:g}" for d in dimensions))
    field_2 = f"{file_generation_type:.5f}" if version == "LM-63-2019" else "1"
    lines.append(f"{ballast_factor:g} {field_2} {input_watts:g}")
    lines += _numbers(vertical) + _numbers(horizontal)
    for row in candela:
        lines += _numbers(row)
    return "\n".join(lines) + "\n"


def write_ies(path: str | Path, vertical, horizontal, candela, **header) -> None:
    """Write an LM-63 file atomically (see format_ies for the header keywords)."""
    text = format_ies(vertical, horizontal, candela, **header)
    atomic_write(Path(path), lambda tmp: Path(tmp).write_text(text))


# ---------------------------------------------------------------------------------------------
# Summaries: beam and field angles, `phongcl light info`, `phongcl light plot`.

PLANES = ((0.0, "C0-C180"), (90.0, "C90-C270"))


def plane_profile(ph: Photometry, c: float, step: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Candela along the vertical plane through C and C + 180, as a function of a signed angle
    theta in [-180, 180] degrees: theta >= 0 is gamma = theta in the C half-plane, theta < 0 is
    gamma = -theta in the C + 180 half-plane."""
    theta = np.linspace(-180.0, 180.0, int(round(360.0 / step)) + 1)
    values = np.where(theta >= 0, ph.candela_at(np.abs(theta), c), ph.candela_at(np.abs(theta), c + 180.0))
    return theta, values


def spread_angle(ph: Photometry, c: float, fraction: float) -> float | None:
    """Full angle, degrees, in the plane C / C+180 between the two directions either side of the
    plane's peak where the intensity falls to `fraction` of that peak (linear interpolation between
    0.05-degree samples). None where it never falls that low on one side."""
    theta, values = plane_profile(ph, c)
    peak = values.max()
    if not peak > 0:
        return None
    level = fraction * peak
    p = int(values.argmax())
    above = values >= level

    def crossing(indices):
        for k in indices:
            if not above[k]:
                prev = k - 1 if indices.step > 0 else k + 1
                t = (values[prev] - level) / (values[prev] - values[k])
                return theta[prev] + t * (theta[k] - theta[prev])
        return None

    right = crossing(range(p + 1, len(theta), 1))
    left = crossing(range(p - 1, -1, -1))
    return None if right is None or left is None else float(right - left)


def summary(ies: IESFile) -> dict:
    """The facts `phongcl light info` prints."""
    ph = ies.photometry()
    h, v = np.unravel_index(int(ph.candela.argmax()), ph.candela.shape)
    out = {"file": ies.source, "version": ies.version, "keywords": dict(ies.keywords), "tilt": "NONE",
           "photometric_type": "C", "n_lamps": ies.n_lamps, "lumens_per_lamp": ies.lumens_per_lamp,
           "candela_multiplier": ies.candela_multiplier, "units": UNITS[ies.units],
           "dimensions": (ies.width, ies.length, ies.height), "ballast_factor": ies.ballast_factor,
           "file_generation_type": ies.file_generation_type,
           "input_watts": ies.input_watts, "vertical": (float(ies.vertical[0]), float(ies.vertical[-1]), len(ies.vertical)),
           "horizontal": (float(ies.horizontal[0]), float(ies.horizontal[-1]), len(ies.horizontal)),
           "symmetry": ies.symmetry, "peak_cd": ph.peak, "peak_at": (float(ph.vertical[v]), float(ph.horizontal[h])),
           "flux_lm": ph.flux(), "beam": {}, "field": {}, "even_grid": _even_grid_text(ph)}
    for c, name in PLANES:
        out["beam"][name] = spread_angle(ph, c, 0.5)
        out["field"][name] = spread_angle(ph, c, 0.1)
    return out


def _even_grid_text(ph: Photometry) -> str:
    grid = even_grid(ph)
    if grid is None:
        return (f"none of at most {EVEN_GRID_MAX_CELLS} cells with a step a multiple of {EVEN_GRID_UNIT:g} deg: "
                "the readable kernel shades this light")
    v, h, _ = grid
    step = lambda a: f"{a[1] - a[0]:.6g}" if len(a) > 1 else "-"  # noqa: E731
    return (f"{len(v)} x {len(h)} angles, steps {step(v)} x {step(h)} deg (expanded C): the fast kernel "
            "shades this light")


def _steps(angles: np.ndarray) -> str:
    if len(angles) < 2:
        return ""
    d = np.diff(angles)
    return f", step {d[0]:g}" if np.allclose(d, d[0]) else f", steps {d.min():g}..{d.max():g}"


def _count(n: int) -> str:
    return f"{n} angle" + ("" if n == 1 else "s")


def info_text(path: str | Path) -> str:
    """`phongcl light info`: the header, symmetry, angle ranges, peak, flux, beam and field angles."""
    ies = read_ies(path)
    s = summary(ies)
    fmt = lambda a: "none (stays above)" if a is None else f"{a:.1f} deg"  # noqa: E731
    lumens = "absolute photometry (-1)" if s["lumens_per_lamp"] == -1 else f"{s['lumens_per_lamp']:g} lm per lamp"
    lines = [f"file:               {s['file']}", f"format:             {s['version']}"]
    lines += [f"[{k}]".ljust(20) + v.replace("\n", " / ") for k, v in s["keywords"].items()]
    lines += [
        f"tilt:               {s['tilt']}",
        f"photometric type:   {s['photometric_type']}",
        f"lamps:              {s['n_lamps']}, {lumens}",
        f"candela multiplier: {s['candela_multiplier']:g}",
        f"luminous opening:   {' x '.join(f'{d:g}' for d in s['dimensions'])} ({s['units']}; width x length x height)",
        f"ballast factor:     {s['ballast_factor']:g} (reported, not applied); input watts {s['input_watts']:g}",
    ]
    if s["file_generation_type"] is not None:
        lines.append(f"file generation:    {s['file_generation_type']:.5f} (LM-63-2019 file generation type)")
    elif ies.version in ("LM-63-1995", "LM-63-1991", "LM-63-1986"):
        lines.append(f"ballast-lamp factor: {ies.ballast_lamp_factor:g} (reported, not applied)")
    lines += [
        f"vertical angles:    {s['vertical'][0]:g} .. {s['vertical'][1]:g} deg, {_count(s['vertical'][2])}"
        + _steps(ies.vertical),
        f"horizontal angles:  {s['horizontal'][0]:g} .. {s['horizontal'][1]:g} deg, {_count(s['horizontal'][2])}"
        + _steps(ies.horizontal),
        f"symmetry:           {SYMMETRIES[s['symmetry']]}",
        f"even grid:          {s['even_grid']}",
        f"peak:               {s['peak_cd']:.6g} cd at gamma {s['peak_at'][0]:g}, C {s['peak_at'][1]:g} deg",
        f"flux:               {s['flux_lm']:.6g} lm (integral of the interpolated candela table)",
        "beam angle (50%):   " + ", ".join(f"{n} {fmt(s['beam'][n])}" for _, n in PLANES),
        "field angle (10%):  " + ", ".join(f"{n} {fmt(s['field'][n])}" for _, n in PLANES),
    ]
    return "\n".join(lines)


PLOT_FORMATS = (".png", ".svg", ".pdf")       # `phongcl light plot -o`


def plot_polar(path: str | Path, output: str | Path) -> Path:
    """`phongcl light plot`: the polar candela diagram, nadir (gamma 0) down, the C0-C180 plane
    solid (C0 to the right) and the C90-C270 plane dashed (C90 to the right). Written atomically;
    the format follows the output's extension (png, svg, pdf)."""
    output = Path(output)
    if output.resolve() == Path(path).resolve():
        raise IESError(f"{output}: refusing to overwrite the input file")
    if output.suffix.lower() not in PLOT_FORMATS:      # before the work, not as matplotlib's own list
        raise IESError(f"{output}: -o: expected a {', '.join(PLOT_FORMATS)} file, got "
                       f"{output.suffix or 'no extension'}")
    output_folder(output)
    ies = read_ies(path)
    try:
        import matplotlib
    except ImportError:
        raise IESError("phongcl light plot needs matplotlib: pip install 'phongcl[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ph = ies.photometry()
    fig = plt.figure(figsize=(6, 6.4))
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("S")               # nadir at the bottom, as photometric reports draw it
    ax.set_theta_direction(1)                     # positive theta (the C0 / C90 half-planes) to the right
    for (c, name), style in zip(PLANES, ("-", "--")):
        theta, values = plane_profile(ph, c, step=0.25)
        ax.plot(np.radians(theta), values, style, label=name)
    ax.set_thetagrids(range(0, 360, 30), [f"{a if a <= 180 else 360 - a}°" for a in range(0, 360, 30)])
    ax.set_rlabel_position(100)
    ax.set_title(f"{Path(path).name}: candela (peak {ph.peak:.4g} cd)", pad=18)
    ax.legend(loc="upper right", bbox_to_anchor=(1.12, 1.1))
    fig.text(0.97, 0.03, "C0 / C90 side", ha="right", fontsize=9)
    fig.text(0.03, 0.03, "C180 / C270 side", ha="left", fontsize=9)
    fmt = output.suffix.lstrip(".").lower()
    try:
        atomic_write(output, lambda tmp: fig.savefig(tmp, format=fmt, dpi=110))
    except OutputError as exc:                       # it names the path already
        raise IESError(str(exc)) from None
    except (OSError, ValueError) as exc:
        raise IESError(f"{output}: cannot write the plot: {exc}") from None
    finally:
        plt.close(fig)
    return output
