"""Scene model and the TOML scene format `phongcl/1` (documented in scenes/README.md).

The dataclasses below are the one place where every field, its default, its unit and its valid
range are written down; the parser reads them to know which keys exist and how to check them (a new
field of a section is parsed, validated and defaulted with no other change; a new light field also
goes into LIGHT_KEYS, the keys each light kind accepts; a new top-level table into parse_scene).

Conventions: right-handed world; the camera looks down its -Z with +Y up (OpenGL). Angles are
degrees in the file and in this model (cone angles are half-angles); the kernels' data is packed in
radians (shading.pack_lights, fast.goniometric_pack; the reference converts alike). Colours are
linear RGB. Distances are in the G-buffer's units. Light positions and directions are given in world
space. Every number must fit a float32 (|x| <= FLOAT32_MAX), the device's type.
"""
from __future__ import annotations

import difflib
import math
import numbers
import re
import sys
import weakref
from dataclasses import MISSING, dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from . import structs

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

FORMAT = "phongcl/1"
UNBOUNDED = 1e30  # "no limit" for ranges and flaps: finite, so fast-math builds stay valid
LIGHT_NAME = re.compile(r"[A-Za-z0-9_-]+")  # a light's name labels an EXR layer
FLOAT32_MAX = float(np.finfo(np.float32).max)  # every number goes to the device as a float32
FLOAT32_MIN_NORMAL = float(np.finfo(np.float32).tiny)   # below it, -cl-denorms-are-zero builds read 0
#: a Warn or goniometric light's `up` when the file writes none and the light is aimed along +-Y,
#: where the default +Y cannot orient it: world -Z (the default camera's viewing direction)
AIMED_ALONG_Y_UP = (0.0, 0.0, -1.0)
# The layers `phongcl shade --aovs` writes beside the per-light ones (phongcl.compositing): no light
# may be named like one.
AOV_LAYERS = ("ambient", "emission", "diffuse", "specular", "fog", "background")
# Image size limits: a side as OpenEXR tools handle it, and pixels few enough that the kernels'
# 32-bit element indices (3 floats per pixel of an interleaved pass) cannot overflow.
MAX_IMAGE_SIDE = 65536
MAX_IMAGE_PIXELS = (2**31 - 1) // 4
#: what an image size must be, for the messages that refuse one
IMAGE_SIZE_RULE = f"whole numbers from 1 to {MAX_IMAGE_SIDE} per side, at most {MAX_IMAGE_PIXELS} pixels"


def image_size_ok(width, height) -> bool:
    """An image size the kernels can index: whole numbers, 1..MAX_IMAGE_SIDE a side, at most
    MAX_IMAGE_PIXELS pixels (the one test of a scene's gbuffer size, --size and shade's size=)."""
    whole = all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in (width, height))
    return whole and 0 < width <= MAX_IMAGE_SIDE and 0 < height <= MAX_IMAGE_SIDE and width * height <= MAX_IMAGE_PIXELS


MIN_VECTOR_LENGTH = 1e-30   # a direction shorter than this is taken as zero (its square underflows soon after)


def _scene_folder(source) -> Path:
    """The folder a scene's relative paths start from: its file's, or for a scene made in Python
    (source "<scene>") the working directory."""
    return Path.cwd() if str(source) == "<scene>" else Path(source).parent


class SceneError(ValueError):
    """Bad scene input: the message names the file, the key path and what was expected."""


def _field(default: Any, kind: str, doc: str, **check: Any):
    return field(default=default, metadata={"kind": kind, "doc": doc, **check})


def field_choices(cls, name: str) -> tuple:
    """The values a "choice" field of a scene dataclass takes (the one list: the CLI's options and the
    host's tables are checked or built from it)."""
    return next(f.metadata["choices"] for f in fields(cls) if f.name == name)


# ---------------------------------------------------------------------------------------------
# The model. metadata: kind = how the value is read; doc = what it is (with units); checks.

@dataclass(frozen=True)
class Camera:
    position: tuple = _field((0.0, 0.0, 0.0), "vec3", "eye position, world units")
    look_at: tuple = _field((0.0, 0.0, -1.0), "vec3", "point the camera looks at, world")
    up: tuple = _field((0.0, 1.0, 0.0), "vec3", "world up hint; the image's +Y", nonzero=True)
    fov_y: float = _field(60.0, "float", "vertical field of view, degrees", gt=0.0, lt=180.0)
    matrix: tuple | None = _field(None, "mat4", "16 numbers, row-major world-from-camera; replaces position/look_at/up")
    # Blender's lens model, an alternative to fov_y: tan(half fov) = sensor / (2 focal_length) along
    # the dimension the sensor fit picks; the other follows from the image aspect (square pixels).
    focal_length: float | None = _field(None, "float", "Blender lens focal length, mm; replaces fov_y", gt=0.0)
    sensor_width: float = _field(36.0, "float", "Blender sensor width, mm (with focal_length)", gt=0.0)
    sensor_height: float = _field(24.0, "float", "Blender sensor height, mm (used with sensor_fit VERTICAL only)", gt=0.0)
    sensor_fit: str = _field("AUTO", "choice", "AUTO: sensor_width spans the larger image dimension; HORIZONTAL: "
                             "the width; VERTICAL: sensor_height spans the height",
                             choices=("AUTO", "HORIZONTAL", "VERTICAL"))

    def tan_half_fov(self, width: int, height: int, pixel_aspect: float = 1.0) -> tuple[float, float]:
        """(tan of half the horizontal fov, tan of half the vertical fov) of a width x height image
        whose pixels are pixel_aspect times as wide as they are tall (EXR's pixelAspectRatio)."""
        wide = width * pixel_aspect                  # the image's width in units of pixel height
        if self.focal_length is not None:
            fit = self.sensor_fit
            if fit == "AUTO":
                fit = "HORIZONTAL" if wide >= height else "VERTICAL_WIDTH"
            if fit == "HORIZONTAL":
                tx = self.sensor_width / (2.0 * self.focal_length)
                return tx, tx * height / wide
            sensor = self.sensor_width if fit == "VERTICAL_WIDTH" else self.sensor_height
            ty = sensor / (2.0 * self.focal_length)
            return ty * wide / height, ty
        ty = math.tan(math.radians(self.fov_y) / 2.0)
        return ty * wide / height, ty

    def view_rays(self, width: int, height: int, pixel_aspect: float = 1.0, window=None) -> np.ndarray:
        """(H, W, 3) camera-space ray through each pixel centre, with z = -1 (so a planar depth
        t gives P = t * ray). Row 0 is the top of the image; pixel (i, j) centre is (i+0.5, j+0.5).
        window: (x offset, y offset, full width, full height) when these pixels are a data window
        inside a larger display window, which is what the camera frames."""
        ox, oy, full_w, full_h = window if window is not None else (0, 0, width, height)
        tx, ty = self.tan_half_fov(full_w, full_h, pixel_aspect)
        x = (2.0 * (np.arange(width) + ox + 0.5) / full_w - 1.0) * tx
        y = (1.0 - 2.0 * (np.arange(height) + oy + 0.5) / full_h) * ty
        rays = np.empty((height, width, 3))
        rays[..., 0] = x[None, :]
        rays[..., 1] = y[:, None]
        rays[..., 2] = -1.0
        return rays

    def world_from_camera(self) -> np.ndarray:
        """4x4 world-from-camera matrix (columns: camera +X, +Y, +Z axes and eye, in world)."""
        if self.matrix is not None:
            return np.array(self.matrix, dtype=np.float64).reshape(4, 4)
        eye = np.array(self.position, dtype=np.float64)
        back = eye - np.array(self.look_at, dtype=np.float64)          # camera +Z points backwards
        back /= np.linalg.norm(back)
        right = np.cross(np.array(self.up, dtype=np.float64), back)
        right /= np.linalg.norm(right)
        up = np.cross(back, right)
        m = np.eye(4)
        m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, up, back, eye
        return m


@dataclass(frozen=True)
class GBufferSpec:
    path: str | None = _field(None, "path", "G-buffer file (.exr or .npz), relative to the scene file")
    procedural: str | None = _field(None, "choice", "generated G-buffer", choices=("spheres", "plane", "studio"))
    space: str = _field("world", "choice", "space of the P and N passes", choices=("world", "view"))
    depth: str = _field("planar", "choice", "meaning of a depth pass: distance along the camera axis (planar), along "
                        "the ray (radial), or 1 / the planar distance (inverse: Nuke's classic depth.Z, 0 where "
                        "nothing was hit)", choices=("planar", "radial", "inverse"))
    width: int = _field(640, "int", "procedural: width in pixels", gt=0, le=MAX_IMAGE_SIDE)
    height: int = _field(360, "int", "procedural: height in pixels", gt=0, le=MAX_IMAGE_SIDE)
    seed: int = _field(7, "int", "procedural: random seed of the layout", ge=0)
    layer: str | None = _field(None, "str", "Blender view layer to read when the file has several")
    channels: "ChannelMap" = _field(None, "table", "explicit pass -> channel names; overrides the detected layout",
                                    table="ChannelMap")


# GBufferSpec fields that only one G-buffer source reads (the parser refuses them with the other).
GBUFFER_PROCEDURAL_KEYS = {"width", "height", "seed"}
GBUFFER_FILE_KEYS = {"space", "depth", "layer", "channels"}


@dataclass(frozen=True)
class ChannelMap:
    """[gbuffer.channels]: a channel name ("dd.y.T"), a prefix whose suffixes are found (.X/.Y/.Z,
    .R/.G/.B, .x/.y/.z, .r/.g/.b, .red/.green/.blue), or a list of exact names. See phongcl.layouts."""
    position: Any = _field(None, "channel", "world/view position, 3 channels")
    normal: Any = _field(None, "channel", "normal, 3 channels")
    depth: Any = _field(None, "channel", "depth, 1 channel (planar, radial or inverse, see gbuffer.depth)")
    albedo: Any = _field(None, "channel", "diffuse colour kd, 3 channels")
    specular: Any = _field(None, "channel", "specular colour ks, 3 channels")
    matid: Any = _field(None, "channel", "material index (float or int), 1 channel")
    alpha: Any = _field(None, "channel", "coverage, 1 channel")


@dataclass(frozen=True)
class Shading:
    specular: str = _field("blinn", "choice", "'blinn': (N.H)^ns, H = normalize(L+V); 'phong': (V.R)^ns, R = 2(N.L)N - L",
                           choices=("blinn", "phong"))
    viewer: str = _field("local", "choice", "'local': V = normalize(eye - P); 'infinite': V = camera +Z",
                         choices=("local", "infinite"))
    ambient: tuple = _field((0.1, 0.1, 0.1), "rgb", "I_a, ambient intensity")
    background: tuple = _field((0.0, 0.0, 0.0), "rgb", "colour of background pixels (alpha 0)")
    pow: str = _field("exp2", "choice", "implementation of x^ns on the device",
                      choices=("pow", "powr", "native_powr", "exp2", "schlick", "squaring"))
    engine: str = _field("auto", "choice", "'fast': kernels/shade_fast.cl (tiled light culling, own inline math, "
                         "see phongcl.fast); 'simple': the readable kernels/shade.cl; 'auto': fast where it supports "
                         "the scene (not a pow other than exp2, more lights than phongcl.fast.MAX_LIGHTS, a goniometric "
                         "table on no even grid, a light that may be more than 1e19 units from a surface point (a Warn "
                         "light 1e18, a Phong point light without linear attenuation 1e15), or a device whose "
                         "__constant memory cannot hold MAX_LIGHTS lights; see phongcl.fast.unsupported), else "
                         "simple; 'fast' refuses such a scene",
                         choices=("auto", "fast", "simple"))
    light_threshold: float = _field(0.0, "float", "a point/spot/Warn/goniometric light ends where att * max(colour * "
                                    "intensity) (goniometric: times the table's peak candela) falls below this (its range becomes the smaller of the two); 0: each light's "
                                    "own range only. Lets tiled culling skip far lights; changes each pixel by at "
                                    "most threshold * (kd + ks) per light", ge=0.0)


@dataclass(frozen=True)
class Fog:
    mode: str = _field("none", "choice", "f of C = f C + (1 - f) color: 'none' (no fog: the default without a [fog] "
                       "table); 'exp': exp(-density r) (the default in one); 'exp2': exp(-(density r)^2); 'linear': "
                       "(end - r)/(end - start) clamped to [0, 1]",
                       choices=structs.FOG_MODES, table_default="exp")
    density: float = _field(0.05, "float", "k, per world unit (exp, exp2)", ge=0.0)
    start: float = _field(0.0, "float", "linear: distance where fog begins, world units", ge=0.0)
    end: float = _field(100.0, "float", "linear: distance of full fog, world units", gt=0.0)
    color: tuple = _field((0.0, 0.0, 0.0), "rgb", "fog colour: C = f C + (1 - f) color")
    distance: str = _field("radial", "choice", "'radial': r = |P - eye|; 'planar': depth along the camera axis",
                           choices=("radial", "planar"))


@dataclass(frozen=True)
class Material:
    ka: tuple = _field((1.0, 1.0, 1.0), "rgb", "ambient reflectivity")
    kd: tuple = _field((0.8, 0.8, 0.8), "rgb", "diffuse reflectivity (the albedo pass replaces it)")
    ks: tuple = _field((0.5, 0.5, 0.5), "rgb", "specular reflectivity (a specular-colour pass replaces it)")
    shininess: float = _field(32.0, "float", "n_s, specular exponent", gt=0.0)
    emission: tuple = _field((0.0, 0.0, 0.0), "rgb", "emitted radiance, added as is")


@dataclass(frozen=True)
class Flaps:
    x: tuple = _field((-UNBOUNDED, UNBOUNDED), "interval", "[min, max] along the light frame's x, world units")
    y: tuple = _field((-UNBOUNDED, UNBOUNDED), "interval", "[min, max] along the light frame's y (toward up), "
                      "world units")
    z: tuple = _field((-UNBOUNDED, UNBOUNDED), "interval", "[min, max] along the light's axis, world units")


@dataclass(frozen=True)
class Distribution:
    """lights[].distribution: an inline goniometric table laid out as in an IES file (type C; see phongcl.ies)."""
    vertical: tuple = _field((), "floats", "vertical angles from the axis (nadir), degrees: a range 0-90, 90-180 or 0-180")
    horizontal: tuple = _field((0.0,), "floats", "horizontal angles C, degrees: 0 alone (rotational), 0-90, 0-180, "
                               "90-270 or 0-360")
    candela: tuple = _field((), "grid", "candela[h][v]: one row of len(vertical) values per horizontal angle")


class _KindDefault(tuple):
    """Light.attenuation's default, one instance per light kind ("*": every kind without its own):
    told apart from the same value given explicitly by identity, so that a Light made without the
    field holds its kind's default and keeps following its kind, also through
    dataclasses.replace(light, type=...) (a goniometric light's inverse square, [1, 0, 0] for the
    others). Copies, pickles and dataclasses.asdict give back the instances."""
    _instances: dict = {}

    def __new__(cls, kind="*"):
        if not isinstance(kind, str):                # dataclasses.asdict rebuilds it from its items
            values = tuple(kind)
            kind = next((k for k, v in cls._instances.items() if tuple(v) == values), "*")
        return cls._instances[kind]

    @classmethod
    def define(cls, kind: str, values: tuple) -> "_KindDefault":
        instance = cls._instances[kind] = tuple.__new__(cls, values)
        instance.kind = kind
        return instance

    def __reduce__(self):
        return (_KindDefault, (self.kind,))

    def __copy__(self):
        return self

    def __deepcopy__(self, memo):
        return self


_ATTENUATION_DEFAULT = _KindDefault.define("*", (1.0, 0.0, 0.0))   # the kinds' own: after Light


@dataclass(frozen=True)
class Light:
    type: str = _field("point", "choice", "light kind", choices=structs.LIGHT_KINDS)
    name: str | None = _field(None, "str", "label (letters, digits, _ and -): names the light's --per-light layer; "
                              "default light<k>_<type>")
    color: tuple = _field((1.0, 1.0, 1.0), "rgb", "I_l, linear RGB")
    intensity: float = _field(1.0, "float", "multiplies color; goniometric: I_l = color * intensity * candela(gamma, C) "
                              "of the table, so with attenuation [0, 0, 1] intensity 1 gives lux at metre distances", ge=0.0)
    position: tuple = _field((0.0, 0.0, 0.0), "vec3", "world position (point, spot, warn, goniometric)")
    direction: tuple = _field((0.0, 0.0, -1.0), "vec3", "the way the light travels, world (L = -direction); "
                              "goniometric: the photometric axis (nadir, vertical angle 0)", nonzero=True)
    attenuation: tuple = _field(_ATTENUATION_DEFAULT, "attenuation", "a0, a1, a2 of 1/(a0 + a1 d + a2 d^2), d in world units, "
                                "each 0 or a float32 normal number (>= 1.18e-38); goniometric lights default to inverse square (candela already carries the intensity; "
                                "in Python too, also for a Light whose type replace() changes)",
                                per_type={"goniometric": (0.0, 0.0, 1.0)})
    range: float = _field(UNBOUNDED, "float", "no light beyond this distance, world units", gt=0.0)
    exponent: float = _field(0.0, "float", "spot: a of cos^a; warn: concentration c", ge=0.0)
    cutoff: float = _field(90.0, "float", "spot: cone half-angle, degrees", gt=0.0, le=90.0)
    cone: float = _field(90.0, "float", "warn: cone half-angle, degrees", gt=0.0, le=90.0)
    softness: float = _field(0.0, "float", "degrees of smooth edge inside the cone; 0 = hard", ge=0.0)
    up: tuple = _field((0.0, 1.0, 0.0), "vec3", "warn: orients the flaps (frame y); goniometric: direction of the "
                       "C0 half-plane (C90 is counter-clockwise seen from above the luminaire); not written, for a "
                       "light aimed along +-Y: [0.0, 0.0, -1.0]", nonzero=True)
    flaps: Flaps = _field(Flaps(), "table", "warn: box in the light frame (x, y, z = axis)", table=Flaps)
    flap_softness: float = _field(0.0, "float", "warn: width of the flaps' smooth edge, world units", ge=0.0)
    ies: str | None = _field(None, "path", "goniometric: IES LM-63 file (type C, TILT=NONE), relative to the scene file")
    distribution: Distribution | None = _field(None, "table", "goniometric: inline table instead of `ies`",
                                               table=Distribution)
    # Not a file key: the checked, symmetry-expanded table of `ies` or `distribution` (set by the
    # parser; lights naming one file share one Photometry and so one device table).
    photometry: Any = field(default=None, compare=False, repr=False)

    @property
    def half_angle(self) -> float:
        """The cone's half-angle in degrees: a spot light's cutoff, a Warn light's cone."""
        return self.cutoff if self.type == "spot" else self.cone

    @property
    def peak_intensity(self) -> float:
        """max(colour * intensity), times the table's peak candela for a goniometric light: the most
        it gives at unit attenuation ([shading] light_threshold, float32 limits)."""
        candela = self.photometry.peak if self.type == "goniometric" and self.photometry is not None else 1.0
        return max(self.color) * self.intensity * candela

    def __post_init__(self):
        # A kind's own defaults for fields left out, in Python as in a file: Light(type="goniometric")
        # had been constant attenuation [1, 0, 0], 16x too bright at 4 units where a file's is inverse
        # square. (Another light's default handed over as it is counts as left out too: write the
        # numbers to give them.)
        for f in fields(self):
            if isinstance(getattr(self, f.name), _KindDefault):      # a default: this kind's own
                object.__setattr__(self, f.name, _KindDefault(self.type if self.type in f.metadata.get(
                    "per_type", {}) else "*"))


for _kind, _values in next(f for f in fields(Light) if f.name == "attenuation").metadata["per_type"].items():
    _KindDefault.define(_kind, _values)              # a kind's own attenuation default (goniometric)


#: tan(half the field of view) a camera may have: beyond, float32 ray directions lose the pixels
#: apart (a focal_length of 1e-300 had overflowed them: a blank image)
TAN_HALF_FOV_LIMITS = (1e-6, 1e6)
#: camera keys of Blender's lens model, meaningful only with focal_length
SENSOR_KEYS = ("sensor_width", "sensor_height", "sensor_fit")
#: fog keys that only some modes read (color and distance: every mode but "none")
FOG_MODE_KEYS = {"density": ("exp", "exp2"), "start": ("linear",), "end": ("linear",),
                 "color": ("exp", "exp2", "linear"), "distance": ("exp", "exp2", "linear")}


# Keys each light kind accepts (besides type, color, intensity).
LIGHT_KEYS = {
    "directional": {"direction"},
    "point": {"position", "attenuation", "range"},
    "spot": {"position", "direction", "attenuation", "range", "exponent", "cutoff", "softness"},
    "warn": {"position", "direction", "attenuation", "range", "exponent", "cone", "softness", "up", "flaps",
             "flap_softness"},
    "goniometric": {"position", "direction", "up", "attenuation", "range", "ies", "distribution"},
}


def light_name(index: int, light: "Light") -> str:
    """The light's label (its --per-light EXR layer): its name, else light<index>_<type>, index in
    the scene's light list."""
    return light.name or f"light{index}_{light.type}"


def per_type_defaults(cls, kind: str) -> dict:
    """Fields whose default differs for this light kind (metadata per_type), e.g. the inverse-square
    attenuation of goniometric lights, as a Light left without them holds them (_KindDefault:
    Light.__post_init__ puts them in); scene_document compares with them."""
    return {f.name: (_KindDefault(kind) if isinstance(f.default, _KindDefault) else f.metadata["per_type"][kind])
            for f in fields(cls) if kind in f.metadata.get("per_type", {})}


@dataclass(frozen=True)
class Scene:
    camera: Camera = field(default_factory=Camera)
    gbuffer: GBufferSpec = field(default_factory=GBufferSpec)
    shading: Shading = field(default_factory=Shading)
    fog: Fog = field(default_factory=Fog)
    materials: tuple | None = None      # None: the G-buffer's own table (procedural), else (Material(),)
    lights: tuple = ()
    source: Path | None = None          # the scene file, for messages and relative paths
    has_camera: bool = True             # False: the file had no [camera] (a world-space G-buffer file needs one)

    def resolve(self, relative: str) -> Path:
        """A path the scene file names, relative to the file's folder (no file: the working directory)."""
        return (_scene_folder(self.source if self.source is not None else "<scene>") / relative).resolve()

    def with_overrides(self, **shading_overrides) -> "Scene":
        """A copy with [shading] fields replaced (the CLI's --specular and friends)."""
        clean = {k: v for k, v in shading_overrides.items() if v is not None}
        return replace(self, shading=replace(self.shading, **clean)) if clean else self


# ---------------------------------------------------------------------------------------------
# Parsing and validation.

class _Reader:
    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, expected: str, got: Any = MISSING) -> None:
        shown = "" if got is MISSING else repr(got)
        if len(shown) > 80:                          # a 400-digit number had been echoed whole
            shown = shown[:60] + f"... ({len(shown)} characters)"
        tail = "" if got is MISSING else f", got {shown}"
        raise SceneError(f"{self.source}: {where}: expected {expected}{tail}")

    def unknown(self, where: str, key: str, names) -> None:
        """A key the table does not have: the known ones, and the nearest as a hint."""
        near = difflib.get_close_matches(key, names, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise SceneError(f"{self.source}: {where}: no such key{hint}; known keys are " + ", ".join(sorted(names)))

    def number(self, where, value):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):   # NumPy scalars too
            self.fail(where, "a finite number", value)
        if abs(value) > FLOAT32_MAX:                 # before isfinite: a huge TOML integer overflows float
            self.fail(where, f"a number a float32 holds (|x| <= {FLOAT32_MAX:.4g})", value)
        if not math.isfinite(value):
            self.fail(where, "a finite number", value)
        return float(value)

    def vector(self, where, value, n, what):
        if isinstance(value, (tuple, np.ndarray)):     # from Python: a tuple or an array (a matrix's 4 x 4 too)
            try:
                flat = np.asarray(value, dtype=object).ravel()
            except ValueError:                           # ragged: refused below as it is
                flat = None
            if flat is not None and flat.size == n:
                value = list(flat)
        if not isinstance(value, list) or len(value) != n:
            self.fail(where, f"{what} (a list of {n} numbers)", value)
        return tuple(self.number(f"{where}[{i}]", v) for i, v in enumerate(value))

    def value(self, where: str, f, value):
        meta = f.metadata
        kind = meta["kind"]
        if kind == "float":
            out = self.number(where, value)
        elif kind == "int":
            # numbers.Integral: NumPy's integers too (a Python-made spec's np.int64 width had been
            # refused as "expected an integer"); bool is an int to Python, not to a scene
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
                self.fail(where, "an integer", value)
            out = int(value)
        elif kind == "choice":
            if not isinstance(value, str) or value not in meta["choices"]:
                self.fail(where, "one of " + ", ".join(repr(c) for c in meta["choices"]), value)
            out = value
        elif kind == "path":
            if not isinstance(value, str) or not value:
                self.fail(where, "a file path (string)", value)
            out = value
        elif kind in ("vec3", "rgb"):
            out = self.vector(where, value, 3, "an RGB colour" if kind == "rgb" else "a 3-vector")
            if kind == "rgb" and min(out) < 0:
                self.fail(where, "non-negative colour components", value)
            if meta.get("nonzero") and not math.hypot(*out) >= MIN_VECTOR_LENGTH:
                self.fail(where, f"a non-zero vector (length >= {MIN_VECTOR_LENGTH:g})", value)
        elif kind == "str":
            if not isinstance(value, str) or not value:
                self.fail(where, "a non-empty string", value)
            out = value
        elif kind == "channel":
            if isinstance(value, list) and value and all(isinstance(v, str) and v for v in value):
                out = tuple(value)
            elif isinstance(value, str) and value:
                out = value
            else:
                self.fail(where, "a channel name, a channel prefix, or a list of channel names", value)
        elif kind == "mat4":
            out = self.vector(where, value, 16, "a 4x4 matrix")
        elif kind == "interval":
            out = self.vector(where, value, 2, "an interval [min, max]")
            if out[0] > out[1]:
                self.fail(where, "min <= max", value)
        elif kind == "attenuation":
            out = self.vector(where, value, 3, "attenuation [a0, a1, a2]")
            if min(out) < 0:
                self.fail(where, "non-negative coefficients [a0, a1, a2]", value)
            if not any(out):
                self.fail(where, "at least one non-zero coefficient", value)
            if any(0.0 < c < FLOAT32_MIN_NORMAL for c in out):   # a denormal: 0 on the device, 1/a0 inf here
                self.fail(where, f"coefficients 0 or at least {FLOAT32_MIN_NORMAL:.3g} (float32's smallest "
                          "normal number: the device reads smaller ones as 0)", value)
        elif kind == "floats":
            if not isinstance(value, list) or not value:
                self.fail(where, "a non-empty list of numbers", value)
            out = tuple(self.number(f"{where}[{i}]", v) for i, v in enumerate(value))
        elif kind == "grid":
            if not isinstance(value, list) or not value or not all(isinstance(row, list) for row in value):
                self.fail(where, "a non-empty list of rows (lists of numbers)", value)
            out = tuple(tuple(self.number(f"{where}[{i}][{j}]", v) for j, v in enumerate(row))
                        for i, row in enumerate(value))
        elif kind == "table":
            table = meta["table"]
            out = self.table(where, globals()[table] if isinstance(table, str) else table, value)
        else:  # pragma: no cover
            raise AssertionError(kind)
        for op, test, words in (("gt", lambda a, b: a > b, ">"), ("ge", lambda a, b: a >= b, ">="),
                                ("lt", lambda a, b: a < b, "<"), ("le", lambda a, b: a <= b, "<=")):
            if op in meta and not test(out, meta[op]):
                self.fail(where, f"a value {words} {meta[op]}", value)
        return out

    def table(self, where: str, cls, data, allowed: set | None = None):
        if not isinstance(data, dict):
            self.fail(where, "a table", data)
        known = {f.name: f for f in fields(cls) if "kind" in f.metadata}
        # a table written in the file: fields whose default differs there (Fog.mode)
        kwargs = {name: f.metadata["table_default"] for name, f in known.items() if "table_default" in f.metadata}
        for key, value in data.items():
            path = f"{where}.{key}" if where else key
            if key not in known or (allowed is not None and key not in allowed):
                self.unknown(path, key, allowed if allowed is not None else known)
            kwargs[key] = self.value(path, known[key], value)
        return cls(**kwargs)


def parse_materials(raw, reader: "_Reader | str", where: str = "materials") -> tuple:
    """A material table as a scene file's [[materials]] are checked (the same fields, rules and
    messages; `reader` or the source it names), e.g. a G-buffer header's phongcl:materials."""
    r = reader if isinstance(reader, _Reader) else _Reader(str(reader))
    if not isinstance(raw, list) or not raw:
        r.fail(where, "a non-empty array of tables ([[materials]])", raw)
    return tuple(r.table(f"{where}[{i}]", Material, m) for i, m in enumerate(raw))


def parse_scene(data: dict, source: str | Path = "<scene>") -> Scene:
    """Validate a decoded TOML document and build the Scene."""
    r = _Reader(str(source))
    top = {"format", "camera", "gbuffer", "shading", "fog", "materials", "lights"}
    for key in data:
        if key not in top:
            r.unknown(key, key, top)
    fmt = data.get("format", FORMAT)
    if fmt != FORMAT:
        r.fail("format", f"{FORMAT!r}", fmt)

    camera = r.table("camera", Camera, data.get("camera", {}))
    if camera.matrix is not None and any(k in data.get("camera", {}) for k in ("position", "look_at", "up")):
        r.fail("camera.matrix", "either matrix or position/look_at/up, not both")
    if camera.focal_length is not None and "fov_y" in data.get("camera", {}):
        r.fail("camera.focal_length", "either focal_length (with sensor_width/sensor_fit) or fov_y, not both")
    # the field's tangent as float32 rays can hold it, along the sensor dimension the fit uses
    for key in (("sensor_height",) if camera.sensor_fit == "VERTICAL" else ("sensor_width",)):
        t = getattr(camera, key) / (2.0 * camera.focal_length) if camera.focal_length is not None else 1.0
        if not TAN_HALF_FOV_LIMITS[0] <= t <= TAN_HALF_FOV_LIMITS[1]:
            r.fail("camera.focal_length", f"a value giving {key} / (2 focal_length) from {TAN_HALF_FOV_LIMITS[0]:g} "
                   f"to {TAN_HALF_FOV_LIMITS[1]:g} (a field of view the float32 rays can hold)", camera.focal_length)
    if not TAN_HALF_FOV_LIMITS[0] <= math.tan(math.radians(camera.fov_y) / 2.0) <= TAN_HALF_FOV_LIMITS[1]:
        low, high = (2 * math.degrees(math.atan(t)) for t in TAN_HALF_FOV_LIMITS)   # stated inside the limits
        r.fail("camera.fov_y", f"a field of view from {math.ceil(low * 1e6) / 1e6:.6f} to {math.floor(high * 1e4) / 1e4:.4f} "
               "degrees (float32 rays)", camera.fov_y)
    for key in SENSOR_KEYS:
        if camera.focal_length is None and key in data.get("camera", {}):   # refused, not ignored
            raise SceneError(f"{r.source}: camera.{key}: applies only with camera.focal_length (Blender's lens), "
                             "not with fov_y")
    if camera.matrix is not None:
        m = camera.world_from_camera()
        rot = m[:3, :3]
        if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-4) or np.linalg.det(rot) <= 0 or \
                not np.allclose(m[3], [0, 0, 0, 1]):
            r.fail("camera.matrix", "a rigid transform (orthonormal rotation, det +1, last row 0 0 0 1)")
    else:
        back = np.subtract(camera.position, camera.look_at)
        if not np.linalg.norm(back) > 0:
            r.fail("camera.look_at", "a point different from camera.position", list(camera.look_at))
        if np.linalg.norm(np.cross(camera.up, back)) < 1e-9 * np.linalg.norm(back) * np.linalg.norm(camera.up):
            r.fail("camera.up", "a vector not parallel to the viewing direction", list(camera.up))

    gbuffer = r.table("gbuffer", GBufferSpec, data.get("gbuffer", {}))
    if not image_size_ok(gbuffer.width, gbuffer.height):
        r.fail("gbuffer.width", f"width x height {IMAGE_SIZE_RULE}", f"{gbuffer.width}x{gbuffer.height}")
    if (gbuffer.path is None) == (gbuffer.procedural is None):
        r.fail("gbuffer", "exactly one of gbuffer.path or gbuffer.procedural")
    if gbuffer.path is not None:
        base = _scene_folder(source)
        if not (base / gbuffer.path).is_file():
            r.fail("gbuffer.path", "an existing file", str(base / gbuffer.path))
    stray = GBUFFER_FILE_KEYS if gbuffer.procedural is not None else GBUFFER_PROCEDURAL_KEYS
    for key in data.get("gbuffer", {}):
        if key in stray:                             # accepted by GBufferSpec, meaningless for this source
            this, other = (("gbuffer.procedural", "a G-buffer file (gbuffer.path)") if gbuffer.procedural is not None
                           else ("gbuffer.path", "gbuffer.procedural"))
            raise SceneError(f"{r.source}: gbuffer.{key}: applies only to {other}, not with {this}")

    shading = r.table("shading", Shading, data.get("shading", {}))
    fog = r.table("fog", Fog, data["fog"]) if "fog" in data else Fog()   # no table: Fog's defaults (no fog)
    if fog.mode == "linear" and not fog.end > fog.start:
        r.fail("fog.end", f"a value > fog.start ({fog.start})", fog.end)
    for key in data.get("fog", {}):
        modes = FOG_MODE_KEYS.get(key)
        if modes is not None and fog.mode not in modes:      # refused, not ignored (as a light's keys)
            raise SceneError(f"{r.source}: fog.{key}: applies only to fog.mode " + " or ".join(map(repr, modes))
                             + f", not {fog.mode!r}")

    materials = None                                 # absent: the G-buffer's own table, or one default Material
    if "materials" in data:
        materials = parse_materials(data["materials"], r)

    raw_lights = data.get("lights", [])
    if not isinstance(raw_lights, list):
        r.fail("lights", "an array of tables ([[lights]])", raw_lights)
    lights = []
    photometries: dict = {}                          # resolved IES path -> Photometry, shared by its lights
    taken: dict = {}                                 # label (explicit name or default) -> index of its light
    for i, raw in enumerate(raw_lights):
        where = f"lights[{i}]"
        if not isinstance(raw, dict):
            r.fail(where, "a table", raw)
        kind = raw.get("type", Light.type)
        if not isinstance(kind, str) or kind not in LIGHT_KEYS:
            r.fail(f"{where}.type", "one of " + ", ".join(repr(k) for k in LIGHT_KEYS), kind)
        light = r.table(where, Light, raw, allowed={"type", "name", "color", "intensity"} | LIGHT_KEYS[kind])
        if light.name is not None:
            if not LIGHT_NAME.fullmatch(light.name):
                r.fail(f"{where}.name", "letters, digits, '_' and '-' only (it names an EXR layer)", light.name)
            if light.name in AOV_LAYERS:
                r.fail(f"{where}.name", "a name other than the AOV layers' (" + ", ".join(AOV_LAYERS) + ")",
                       light.name)
        label = light_name(i, light)
        if label in taken:
            k = taken[label]
            if light.name:
                r.fail(f"{where}.name", "a name no other light has", light.name)
            # this light's default name is an earlier light's explicit one: that name must change
            r.fail(f"lights[{k}].name", f"a name other than {label!r}, the default name of "
                   f"lights[{i}] (light<k>_<type>)", lights[k].name)
        limit = light.half_angle
        if kind in ("spot", "warn") and light.softness > limit:
            r.fail(f"{where}.softness", f"at most the cone half-angle ({limit} degrees)", light.softness)
        if kind == "goniometric":
            light = replace(light, photometry=_load_photometry(r, where, light, source, photometries))
        if light.peak_intensity > FLOAT32_MAX:                       # the kernels' I_l (times the candela) is a float32
            r.fail(f"{where}.intensity", f"color x intensity{' x the peak candela' if kind == 'goniometric' else ''} "
                   f"within float32 (<= {FLOAT32_MAX:.4g})", light.intensity)
        if kind in ("warn", "goniometric"):
            def parallel(up):
                return np.linalg.norm(np.cross(up, light.direction)) < \
                    1e-6 * np.linalg.norm(up) * np.linalg.norm(light.direction)
            if "up" not in raw and parallel(light.up):   # a downlight: the default up cannot orient it
                light = replace(light, up=AIMED_ALONG_Y_UP)
            if parallel(light.up):
                r.fail(f"{where}.up", "a vector not parallel to direction", list(light.up))
        taken[label] = i
        lights.append(light)
    src = Path(source) if source != "<scene>" else None
    return Scene(camera=camera, gbuffer=gbuffer, shading=shading, fog=fog, materials=materials,
                 lights=tuple(lights), source=src.resolve() if src else None, has_camera="camera" in data)


def _load_photometry(r: _Reader, where: str, light: Light, source, cache: dict):
    """The expanded candela table of a goniometric light: its IES file (read once per scene) or its
    inline distribution. IES errors keep the photometric file's name and line."""
    from . import ies

    if (light.ies is None) == (light.distribution is None):
        r.fail(where, "exactly one of ies (an IES file) or distribution (an inline table) for a goniometric light")
    if light.distribution is not None:
        d = light.distribution
        try:
            return ies.photometry_from_table(d.vertical, d.horizontal, d.candela, source=r.source,
                                             where=f"{where}.distribution")
        except ies.IESError as exc:
            raise SceneError(str(exc)) from None
    try:                     # a NUL byte or a symlink loop: the same message, not ValueError / RuntimeError
        path = (_scene_folder(source) / light.ies).resolve()
        found = path.is_file()
    except (OSError, ValueError, RuntimeError):
        path, found = _scene_folder(source) / light.ies, False
    if not found:
        r.fail(f"{where}.ies", "an existing IES file", str(path))
    if path not in cache:
        try:
            cache[path] = ies.read_ies(path).photometry()
        except ies.IESError as exc:
            raise SceneError(f"{r.source}: {where}.ies: {exc}") from None
    return cache[path]


# ---------------------------------------------------------------------------------------------
# Scenes made or changed in Python.

def _document_value(value):
    if isinstance(value, (tuple, list)):
        return [_document_value(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if is_dataclass(value):
        return _document_table(value)
    return value


def _is_default(value, default) -> bool:
    if default is MISSING:
        return False
    try:
        # same type too: an explicit tuple equal to a kind default (_KindDefault) stays written
        return bool(value == default) and type(value) is type(default)
    except (ValueError, TypeError):                  # an array: compared element by element
        return False


def _document_table(obj, keys=None, keep=(), defaults=None) -> dict:
    """obj's file keys as a scene file would write them: its values that differ from the defaults
    (`defaults`: a light kind's own, per_type_defaults, over the fields')."""
    out = {}
    for f in fields(obj):
        if "kind" not in f.metadata or (keys is not None and f.name not in keys):
            continue
        value = getattr(obj, f.name)
        default = (defaults or {}).get(f.name, f.default)
        # None is "not given" only where that is the field's default (an optional one); elsewhere the
        # parser refuses it, as no file holds it (skipped, a light's intensity=None had passed the
        # check and shaded NaN)
        if (value is None and default is None) or (f.name not in keep and _is_default(value, default)):
            continue
        out[f.name] = _document_value(value)
    return out


#: in scene_document, for a goniometric light whose table is already loaded: a stand-in inline table,
#: so that checking the scene reads no IES file again (the loaded Photometry is kept)
_STAND_IN_DISTRIBUTION = {"vertical": [0.0, 90.0], "horizontal": [0.0], "candela": [[1.0, 1.0]]}


def _light_document(light) -> dict:
    doc = _document_table(light, keys={"type", "name", "color", "intensity"} | LIGHT_KEYS.get(light.type, set()),
                          keep={"type"}, defaults=per_type_defaults(Light, light.type)
                          if light.type in LIGHT_KEYS else None)
    if light.type == "goniometric" and light.photometry is not None:
        doc.pop("ies", None)
        doc["distribution"] = _STAND_IN_DISTRIBUTION
    return doc


def scene_document(scene: Scene) -> dict:
    """The scene as the decoded TOML document parse_scene reads (values that differ from the
    defaults; a G-buffer file's spec as a procedural stand-in, since only loading reads it)."""
    doc = {"format": FORMAT}
    if scene.has_camera:
        camera = _document_table(scene.camera)
        if scene.camera.matrix is not None:          # the matrix replaces position/look_at/up (Camera)
            for key in ("position", "look_at", "up"):
                camera.pop(key, None)
            camera["matrix"] = np.asarray(scene.camera.matrix, dtype=object).ravel().tolist()
        if scene.camera.focal_length is not None:    # focal_length replaces fov_y
            camera.pop("fov_y", None)
        else:                                        # the lens model's keys mean nothing without it
            for key in SENSOR_KEYS:
                camera.pop(key, None)
        doc["camera"] = camera
    doc["gbuffer"] = (_document_table(scene.gbuffer) if scene.gbuffer.path is None
                      else {"procedural": "plane"})
    doc["shading"] = _document_table(scene.shading)
    if scene.fog.mode != "none":
        # the keys its mode reads, as a light's are its kind's (a Python-made Fog may hold others)
        doc["fog"] = _document_table(scene.fog, keep={"mode"}, keys={f.name for f in fields(Fog)
                                     if scene.fog.mode in FOG_MODE_KEYS.get(f.name, (scene.fog.mode,))})
    if scene.materials is not None:
        doc["materials"] = [_document_table(m) for m in scene.materials]
    doc["lights"] = [_light_document(light) for light in scene.lights]
    return doc


_CHECKED: dict = {}      # id(scene) -> (weak reference to it, its checked form or None for itself)


def _check_members(scene: Scene) -> None:
    """SceneError where a Scene's parts are not the model's classes (a dict for a light, None for
    the shading, a dict for a Warn light's flaps): scene_document reads them as those classes (it
    had raised TypeError or AttributeError)."""
    where = scene.source or "<scene>"

    def expect(value, cls, what, optional=False):
        if not (isinstance(value, cls) or (optional and value is None)):
            raise SceneError(f"{where}: {what}: expected a phongcl {cls.__name__}"
                             f"{' or None' if optional else ''}, got {type(value).__name__}")

    for name, cls in (("camera", Camera), ("gbuffer", GBufferSpec), ("shading", Shading), ("fog", Fog)):
        expect(getattr(scene, name), cls, name)
    for name, cls in (("materials", Material), ("lights", Light)):
        table = getattr(scene, name)
        if table is None and name == "materials":
            continue
        if not isinstance(table, (tuple, list)):
            raise SceneError(f"{where}: {name}: expected a tuple of {cls.__name__}, got {type(table).__name__}")
        for i, item in enumerate(table):
            expect(item, cls, f"{name}[{i}]")
    for i, light in enumerate(scene.lights):
        expect(light.flaps, Flaps, f"lights[{i}].flaps")
        expect(light.distribution, Distribution, f"lights[{i}].distribution", optional=True)


def check_scene(scene: Scene) -> Scene:
    """Refuse a Scene whose values no scene file could hold, with parse_scene's message: one made in
    Python or changed with dataclasses.replace, which runs no checks (a specular 'Phong' had been
    shaded as Blinn by the kernels and as Phong by the reference, a shininess 0 had divided by zero).
    Returns the scene as its file form means it: its lights with what the parser adds, a goniometric
    light's table loaded where the Light has none yet, a Warn or goniometric light aimed along +-Y
    with the default up oriented as a file's is (AIMED_ALONG_Y_UP). Checked once per Scene object."""
    entry = _CHECKED.get(id(scene))
    if entry is not None and entry[0]() is scene:
        return entry[1] or scene
    if not isinstance(scene, Scene):
        raise SceneError(f"expected a phongcl Scene (phongcl.load_scene, parse_scene), got {type(scene).__name__}")
    _check_members(scene)
    parsed = parse_scene(scene_document(scene), scene.source or "<scene>")
    lights = tuple(replace(q, ies=o.ies, distribution=o.distribution, photometry=o.photometry)
                   if o.photometry is not None else q for o, q in zip(scene.lights, parsed.lights))
    changed = any(not np.array_equal(q.up, o.up) or q.photometry is not o.photometry
                  for o, q in zip(scene.lights, lights))
    result = replace(scene, lights=lights) if changed else None
    key = id(scene)
    _CHECKED[key] = (weakref.ref(scene, lambda _, key=key: _CHECKED.pop(key, None)), result)
    return result or scene


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file; raises SceneError naming the file and key on bad input."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")     # a leading BOM (Windows editors write one) is no TOML
    except OSError as exc:
        raise SceneError(f"{path}: cannot read the scene file: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise SceneError(f"{path}: not a scene file: expected UTF-8 TOML text, found byte {exc.object[exc.start]:#04x} "
                         f"at offset {exc.start}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None
    return parse_scene(data, path)


def field_docs(cls) -> list[tuple[str, Any, str]]:
    """(name, default, doc) of each field of a model class, for documentation and `--help`."""
    def doc(f):                                      # per-kind defaults are stated from the metadata
        extra = "".join(f"; default for {kind}: {_doc_value(v)}" for kind, v in f.metadata.get("per_type", {}).items())
        return f.metadata["doc"] + extra

    return [(f.name, f.metadata.get("table_default", f.default), doc(f)) for f in fields(cls) if "doc" in f.metadata]


def _doc_value(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, Flaps):
        return "unbounded"
    if isinstance(value, float):
        return "unbounded" if value >= UNBOUNDED else repr(value)
    if isinstance(value, tuple):
        if value and isinstance(value[0], float) and abs(value[0]) >= UNBOUNDED:
            return "unbounded"
        return "[" + ", ".join(_doc_value(v) for v in value) + "]"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


def format_reference() -> str:
    """The field tables of scenes/README.md, generated from the model (a test keeps them in sync)."""
    sections = [("[camera]", Camera), ("[gbuffer]", GBufferSpec), ("[shading]", Shading), ("[fog]", Fog),
                ("[[materials]]", Material), ("[[lights]]", Light), ("lights[].flaps", Flaps),
                ("lights[].distribution", Distribution), ("[gbuffer.channels]", ChannelMap)]
    out = []
    for title, cls in sections:
        out += [f"### {title}", "", "| key | default | meaning |", "| --- | --- | --- |"]
        out += [f"| `{name}` | `{_doc_value(default)}` | {doc.replace('|', '&#124;')} |"
                for name, default, doc in field_docs(cls)]
        out.append("")
    return "\n".join(out)


def refresh_readme(path: str | Path) -> bool:
    """Rewrite the generated field tables of a README between its markers; True if it changed."""
    path = Path(path)
    text = path.read_text()
    begin, end = "<!-- fields:begin -->", "<!-- fields:end -->"
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    new = f"{head}{begin}\n{format_reference()}{end}{tail}"
    if new != text:
        path.write_text(new)
    return new != text


if __name__ == "__main__":  # python -m phongcl.scene scenes/README.md
    print("updated" if refresh_readme(sys.argv[1]) else "up to date")
