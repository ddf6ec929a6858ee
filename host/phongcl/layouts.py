"""Which channels of a renderer's file hold which G-buffer pass: layout detection by channel name.

A *layout* maps the passes phongcl reads (position, normal, depth, albedo, specular, matid, alpha)
to channel names of one file. Detected layouts, tried in this order:

  blender      `<ViewLayer>.Position.X/Y/Z`, `.Normal.X/Y/Z`, `.Depth.Z`, `.DiffCol.R/G/B` (kd),
               `.GlossCol.R/G/B` (ks), `.IndexMA.X` (material index), `.Combined.A` (coverage).
               Any view-layer name; with several, `layer = "..."` in [gbuffer] picks one.
  canonical    phongcl's own names: P.X/Y/Z, N.X/Y/Z, Z, albedo.R/G/B, specular.R/G/B, matid, A.
  arnold/nuke  P, N (vectors), Z or depth.Z, albedo or diffuse_albedo (kd), specular_albedo (ks),
               A, with suffixes .X/.Y/.Z, .x/.y/.z, .R/.G/.B, .r/.g/.b or .red/.green/.blue.
               A bare `specular` layer is *not* taken as ks here (Arnold's `specular` is lighting);
               it is ks only when every other pass uses the canonical names.
  npz          arrays P/position, N/normal, depth/Z, albedo, specular, matid, alpha/A or mask.

An explicit `[gbuffer.channels]` table overrides the detected pass it names (and works where
nothing is detected, e.g. Mitsuba 3's aov integrator): a value is an exact channel name
("dd.y.T"), a prefix whose component suffixes are found ("nn" -> nn.X nn.Y nn.Z), or a list of
exact names. With `layer` set on a non-Blender file, channels under `<layer>.` are detected.

Multi-part EXRs: every part (subimage) is read; a channel name that repeats an earlier part's is
qualified as `<part name>.<channel>`. All parts must have the same data window.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .gbuffer import CANONICAL, GBufferError

PASSES = ("position", "normal", "depth", "albedo", "specular", "matid", "alpha")
VECTOR_PASSES = {"position", "normal", "albedo", "specular"}

TRIPLES = (("X", "Y", "Z"), ("x", "y", "z"), ("R", "G", "B"), ("r", "g", "b"), ("red", "green", "blue"))
SCALAR_SUFFIXES = ("Z", "z", "X", "x", "R", "r", "Y", "V", "v", "T", "I", "A", "red", "alpha", "id")

BLENDER = {  # pass -> (Blender pass name, components)
    "position": ("Position", ("X", "Y", "Z")),
    "normal": ("Normal", ("X", "Y", "Z")),
    "depth": ("Depth", ("Z",)),
    "albedo": ("DiffCol", ("R", "G", "B")),
    "specular": ("GlossCol", ("R", "G", "B")),
    "matid": ("IndexMA", ("X",)),
    "alpha": ("Combined", ("A",)),
}
_BLENDER_RE = re.compile(r"^(?P<layer>.+)\.(?P<pass>Position|Normal|Depth|DiffCol|GlossCol|IndexMA)\.[A-Z]$")

GENERIC_VECTOR = {
    "position": ("P", "Pworld", "P_world", "position", "Position"),
    "normal": ("N", "Nworld", "N_world", "normal", "Normal"),
    "albedo": ("albedo", "diffuse_albedo", "diffuse_color", "DiffCol"),
    "specular": ("specular_albedo", "specular_color", "ks"),
}
GENERIC_SCALAR = {
    "depth": ("Z", "depth", "Depth"),
    "matid": ("matid", "material_id", "materialID", "mat_id", "IndexMA"),
    "alpha": ("A", "alpha", "rgba.A", "RGBA.A", "rgba.alpha"),
}
NPZ_KEYS = {
    "position": ("P", "position"), "normal": ("N", "normal"), "depth": ("depth", "Z"), "albedo": ("albedo",),
    "specular": ("specular",), "matid": ("matid",), "alpha": ("alpha", "A", "mask"),
}


@dataclass
class Layout:
    """What was found: the layout's name, the view layer, and pass -> channel names."""
    name: str
    passes: dict[str, tuple[str, ...]]
    layer: str | None = None
    explicit: tuple[str, ...] = ()     # passes taken from [gbuffer.channels]
    notes: list[str] = field(default_factory=list)

    def describe(self) -> str:
        text = self.name + (f" (view layer {self.layer!r})" if self.layer else "")
        if self.explicit:
            text += " + [gbuffer.channels] for " + ", ".join(self.explicit)
        return text


@dataclass
class ImageFile:
    """Every channel of an image file (all parts), as float32 (H, W) arrays, and its header."""
    path: Path
    channels: dict[str, np.ndarray]
    types: dict[str, str]              # channel -> "half" | "float" | "uint" ... as stored
    parts: list[str]                   # part names (multi-part EXR), "" where unnamed
    data_window: tuple[int, int, int, int]      # x, y, width, height
    display_window: tuple[int, int, int, int]   # full_x, full_y, full_width, full_height
    pixel_aspect: float = 1.0
    spec: object = None                # OpenImageIO ImageSpec of part 0 (metadata to carry to outputs)
    format_name: str = ""


# --- reading --------------------------------------------------------------------------------

def read_image_file(path: str | Path) -> ImageFile:
    """Read all channels of all parts (subimages) of an image file as float32."""
    import OpenImageIO as oiio

    path = Path(path)
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        detail = oiio.geterror().strip().splitlines()
        raise GBufferError(f"{path}: cannot read as an image (not an EXR, or truncated/corrupt): "
                     f"{detail[-1] if detail else 'unknown format'}")
    channels, types, parts = {}, {}, []
    windows = []
    try:
        format_name = inp.format_name()
        spec0 = None
        sub = 0
        while inp.seek_subimage(sub, 0):
            spec = inp.spec()
            if spec0 is None:
                spec0 = oiio.ImageSpec(spec)
            part = spec.getattribute("name") or ""
            parts.append(part)
            windows.append((part or f"part {sub}", (spec.x, spec.y, spec.width, spec.height)))
            pixels = inp.read_image(sub, 0, 0, spec.nchannels, "float")
            if pixels is None:
                raise GBufferError(f"{path}: cannot read the pixels of {windows[-1][0]} (truncated or corrupt file): "
                             f"{(inp.geterror() or oiio.geterror()).strip().splitlines()[-1:] or ''}")
            pixels = np.asarray(pixels, np.float32).reshape(spec.height, spec.width, spec.nchannels)
            formats = [str(f) for f in spec.channelformats] or [str(spec.format)] * spec.nchannels
            for k, name in enumerate(spec.channelnames):
                qualified = name if name not in channels else f"{part or f'part{sub}'}.{name}"
                channels[qualified] = pixels[..., k]
                types[qualified] = formats[k]
            sub += 1
        leftover = (inp.geterror() or "").strip()
    finally:
        inp.close()
    if not channels:
        raise GBufferError(f"{path}: the file has no channels")
    if leftover and "truncated" in leftover.lower():  # pragma: no cover - depends on the reader's wording
        raise GBufferError(f"{path}: truncated or corrupt file: {leftover.splitlines()[-1]}")
    sizes = {w for _, w in windows}
    if len(sizes) > 1:
        listing = "; ".join(f"{name}: {w}x{h} at ({x}, {y})" for name, (x, y, w, h) in windows)
        raise GBufferError(f"{path}: channels of unequal size (parts have different data windows: {listing}); "
                     "all passes must cover the same pixels")
    return ImageFile(path=path, channels=channels, types=types, parts=parts,
                     data_window=windows[0][1],
                     display_window=(spec0.full_x, spec0.full_y, spec0.full_width, spec0.full_height),
                     pixel_aspect=float(spec0.get_float_attribute("PixelAspectRatio", 1.0)), spec=spec0,
                     format_name=format_name)


# --- detection ------------------------------------------------------------------------------

def blender_layers(names) -> list[str]:
    """View layers of a Blender multilayer file, in first-seen order."""
    seen = []
    for n in names:
        m = _BLENDER_RE.match(n)
        if m and m["layer"] not in seen:
            seen.append(m["layer"])
    return seen


def _find_vector(names: set, base: str) -> tuple[str, ...] | None:
    for triple in TRIPLES:
        cand = tuple(f"{base}.{c}" for c in triple)
        if all(c in names for c in cand):
            return cand
    return None


def _find_scalar(names: set, base: str) -> tuple[str, ...] | None:
    if base in names:
        return (base,)
    for suffix in SCALAR_SUFFIXES:
        if f"{base}.{suffix}" in names:
            return (f"{base}.{suffix}",)
    return None


def _detect_generic(names: set) -> tuple[str, dict]:
    passes = {}
    for what, bases in GENERIC_VECTOR.items():
        for base in bases:
            found = _find_vector(names, base)
            if found:
                passes[what] = found
                break
    for what, bases in GENERIC_SCALAR.items():
        for base in bases:
            found = _find_scalar(names, base) if "." not in base else ((base,) if base in names else None)
            if found:
                passes[what] = found
                break
    canonical = bool(passes) and all(passes[w] == CANONICAL[w] for w in passes)
    if "specular" not in passes and all(c in names for c in CANONICAL["specular"]) and \
            all(passes[w] == CANONICAL[w] for w in passes):
        passes["specular"] = CANONICAL["specular"]
        canonical = True
    return ("canonical" if canonical else "arnold/nuke"), passes


def detect(names, *, layer: str | None = None, channels=None, source="<file>") -> Layout:
    """The layout of a file with these channel names (see the module doc), with [gbuffer.channels]
    entries (a phongcl.scene.ChannelMap or dict) applied over the detected passes."""
    names = list(names)
    name_set = set(names)
    layers = blender_layers(names)
    layout = None
    if layers:
        if layer is None and len(layers) > 1:
            raise GBufferError(f"{source}: several view layers ({', '.join(layers)}): choose one with "
                         f"layer = \"...\" in [gbuffer]")
        if layer is not None and layer not in layers:
            raise GBufferError(f"{source}: gbuffer.layer: no view layer {layer!r}; the file has {', '.join(layers)}")
        chosen = layer or layers[0]
        passes = {}
        for what, (blender_pass, comps) in BLENDER.items():
            cand = tuple(f"{chosen}.{blender_pass}.{c}" for c in comps)
            if all(c in name_set for c in cand):
                passes[what] = cand
        layout = Layout("blender", passes, layer=chosen)
    elif layer is not None:
        prefix = f"{layer}."
        inner = {n[len(prefix):] for n in names if n.startswith(prefix)}
        if not inner:
            raise GBufferError(f"{source}: gbuffer.layer: no channels under {prefix!r} in the file")
        kind, passes = _detect_generic(inner)
        layout = Layout(kind, {w: tuple(prefix + c for c in chs) for w, chs in passes.items()}, layer=layer)
    else:
        kind, passes = _detect_generic(name_set)
        layout = Layout(kind if passes else "unknown", passes)

    explicit = _explicit_entries(channels)
    for what, value in explicit.items():
        layout.passes[what] = resolve_channel(value, what, name_set, source)
    if explicit:
        layout.explicit = tuple(explicit)
        if not (set(layout.passes) - set(explicit)):
            layout.name = "explicit"
    return layout


def _explicit_entries(channels) -> dict:
    if channels is None:
        return {}
    if isinstance(channels, dict):
        items = channels.items()
    else:
        items = ((w, getattr(channels, w)) for w in PASSES)
    return {w: v for w, v in items if v is not None}


def resolve_channel(value, what: str, names: set, source) -> tuple[str, ...]:
    """Channel names of one [gbuffer.channels] entry (exact name, prefix, or list)."""
    want = 3 if what in VECTOR_PASSES else 1
    where = f"{source}: gbuffer.channels.{what} = {value!r}"
    listing = ", ".join(sorted(names)[:40]) + (" ..." if len(names) > 40 else "")
    if isinstance(value, (tuple, list)):
        if len(value) != want:
            raise GBufferError(f"{where}: expected {want} channel name(s), got {len(value)}")
        missing = [v for v in value if v not in names]
        if missing:
            raise GBufferError(f"{where}: no channel {', '.join(missing)} in the file; it has {listing}")
        return tuple(value)
    found = _find_vector(names, value) if want == 3 else _find_scalar(names, value)
    if found is None:
        expected = (f"channels {value}.X/Y/Z, .R/G/B, .x/y/z, .r/g/b or .red/green/blue" if want == 3
                    else f"a channel {value} (or {value}.<suffix>)")
        raise GBufferError(f"{where}: expected {expected}; the file has {listing}")
    return found


def stack_passes(image: ImageFile, layout: Layout) -> tuple[dict, dict]:
    """pass -> float32 array ((H, W) or (H, W, 3)) and pass -> stored channel types."""
    passes, types = {}, {}
    for what, names in layout.passes.items():
        arrs = [image.channels[n] for n in names]
        passes[what] = arrs[0] if len(arrs) == 1 else np.stack(arrs, axis=-1)
        types[what] = tuple(image.types.get(n, "float") for n in names)
    return passes, types


def read_npz(path: Path, channels=None) -> tuple[dict, Layout]:
    try:
        data = np.load(path)
        arrays = {k: np.asarray(data[k]) for k in data.files}
    except Exception as exc:  # numpy raises several kinds for a bad archive
        raise GBufferError(f"{path}: cannot read as .npz: {exc}") from None
    passes, found = {}, {}
    for what, keys in NPZ_KEYS.items():
        for key in keys:
            if key in arrays:
                arr = arrays[key]
                if key == "mask":
                    arr = (arr != 0).astype(np.float32)
                passes[what], found[what] = arr, (key,)
                break
    explicit = _explicit_entries(channels)
    for what, key in explicit.items():
        if not isinstance(key, str) or key not in arrays:
            raise GBufferError(f"{path}: gbuffer.channels.{what} = {key!r}: expected the name of an array in the "
                         f".npz; it has {', '.join(sorted(arrays))}")
        passes[what], found[what] = arrays[key], (key,)
    for what, arr in passes.items():
        if what == "matid" and np.issubdtype(arr.dtype, np.integer):
            continue
        passes[what] = np.asarray(arr, np.float32)
    return passes, Layout("npz", found, explicit=tuple(explicit))


def read_passes(path: str | Path, spec=None) -> tuple[dict, dict]:
    """Read a G-buffer file's passes by its detected layout. Returns (passes, info) where info has
    "layout" (Layout), "types" (pass -> stored channel types) and "image" (ImageFile, EXR etc.)."""
    path = Path(path)
    layer = getattr(spec, "layer", None)
    channels = getattr(spec, "channels", None)
    if path.suffix.lower() == ".npz":
        passes, layout = read_npz(path, channels)
        types = {w: (str(np.asarray(a).dtype),) for w, a in passes.items()}
        return passes, {"layout": layout, "types": types, "image": None}
    image = read_image_file(path)
    layout = detect(image.channels, layer=layer, channels=channels, source=path)
    passes, types = stack_passes(image, layout)
    return passes, {"layout": layout, "types": types, "image": image}
