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

Multi-part EXRs: every part's (subimage's) channels are listed; a channel name that repeats an
earlier part's is qualified as `<part name>.<channel>`, and a named part's channels can also be
found as `<part name>.<channel>` (a part "N" holding bare R, G, B gives N.R, N.G, N.B: some writers
name the layer by the part only). A bare channel that is one component of a vector its part holds
whole (a "Pref" or "N" part's X Y Z) is never taken as a one-channel pass such as the depth,
unless the part is named for that pass ("Z"); a bare Z or A beside no such vector ("zdepth"
holding Z, "Ci" holding R G B A) is. The parts the passes come from must have the same data
window; other parts (an autocropped AOV, a cryptomatte) may have their own.
Only the channels a pass uses are read, band by band, straight into the pass arrays.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .gbuffer import CANONICAL, GBufferError
from .images import EXR_INTEGER_TYPES, last_error_line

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
    """An image file's header: every channel of every part (subimage) and where it is stored. The
    pixels are read later, pass by pass (read_pass_arrays), so channels no pass uses are never held."""
    path: Path
    channels: dict[str, tuple[int, int]]   # channel (qualified name) -> (part index, channel index in it)
    types: dict[str, str]              # channel -> "half" | "float" | "uint" ... as stored
    parts: list[str]                   # part names (multi-part EXR), "" where unnamed
    data_window: tuple[int, int, int, int]      # x, y, width, height
    display_window: tuple[int, int, int, int]   # full_x, full_y, full_width, full_height
    pixel_aspect: float = 1.0
    spec: object = None                # OpenImageIO ImageSpec of part 0 (metadata to carry to outputs)
    format_name: str = ""
    part_specs: list = field(default_factory=list)   # ImageSpec of each part (chunking, tiles)
    part_windows: list = field(default_factory=list)  # each part's data window (x, y, width, height)
    aliases: frozenset = frozenset()   # names in `channels` that are a part-qualified second name

    def stored_channels(self) -> list[str]:
        """The channels as the file stores them (no alias), each once."""
        return [name for name in self.channels if name not in self.aliases]


# --- reading --------------------------------------------------------------------------------

def _without_shared_channels(layout: Layout, image: ImageFile) -> Layout:
    """The layout less a detected one-channel pass stored in a channel a vector pass already takes:
    a part "N" holding bare X, Y, Z gives N.X/Y/Z for the normal through its aliases, and its bare Z
    is not also a depth pass (it had been, making every pixel with N.z <= 0 background). A pass named
    in [gbuffer.channels] is kept as named."""
    vector_channels = {image.channels[c] for what in VECTOR_PASSES for c in layout.passes.get(what, ())
                       if c in image.channels}
    shared = [what for what, names in layout.passes.items()
              if what not in VECTOR_PASSES and what not in layout.explicit
              and all(image.channels.get(c) in vector_channels for c in names)]
    if not shared:
        return layout
    passes = {what: names for what, names in layout.passes.items() if what not in shared}
    notes = layout.notes + [f"{', '.join(shared)}: not taken from channels a vector pass uses"]
    return Layout(layout.name, passes, layer=layout.layer, explicit=layout.explicit, notes=notes)


def read_image_file(path: str | Path) -> ImageFile:
    """Read the header of an image file: the channels of all parts (subimages), their stored types,
    the windows. Pixels are read by read_pass_arrays."""
    import OpenImageIO as oiio

    path = Path(path)
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise GBufferError(f"{path}: cannot read as an image (not an EXR, or truncated/corrupt): "
                           f"{last_error_line(oiio.geterror(), 'unknown format')}")
    channels, types, parts, specs = {}, {}, [], []
    windows = []
    try:
        format_name = inp.format_name()
        sub = 0
        while inp.seek_subimage(sub, 0):
            spec = oiio.ImageSpec(inp.spec())
            part = spec.getattribute("name") or ""
            if spec.deep:                            # read as flat scanlines, its samples came out as garbage
                raise GBufferError(f"{path}: {part or f'part {sub}'} is a deep image (samples per pixel): "
                                   "expected flat passes; flatten it first (e.g. oiiotool --flatten, Nuke's DeepToImage)")
            specs.append(spec)
            parts.append(part)
            windows.append((part or f"part {sub}", (spec.x, spec.y, spec.width, spec.height)))
            formats = [str(f) for f in spec.channelformats] or [str(spec.format)] * spec.nchannels
            for k, name in enumerate(spec.channelnames):
                qualified = name if name not in channels else f"{part or f'part{sub}'}.{name}"
                channels[qualified] = (sub, k)
                types[qualified] = formats[k]
            sub += 1
    finally:
        inp.close()
    repeated = sorted({part for part in parts if part and parts.count(part) > 1})
    if repeated:                                     # OpenEXR requires unique names; which one is meant?
        raise GBufferError(f"{path}: {len(parts)} parts, with the name{'s' if len(repeated) > 1 else ''} "
                           f"{', '.join(repr(p) for p in repeated)} more than once: expected one part per "
                           "name (the later one's channels had silently replaced the first's)")
    aliases = set()
    if len(parts) > 1:                               # a named part's bare channels also as <part>.<name>
        for name, (sub, k) in list(channels.items()):
            part = parts[sub]
            alias = f"{part}.{name}"
            if part and "." not in name and alias not in channels:
                channels[alias], types[alias] = (sub, k), types[name]
                aliases.add(alias)
    if not channels:
        raise GBufferError(f"{path}: the file has no channels")
    return ImageFile(path=path, channels=channels, types=types, parts=parts, data_window=windows[0][1],
                     **_header(specs[0]), format_name=format_name, part_specs=specs, aliases=frozenset(aliases),
                     part_windows=[w for _, w in windows])


def _header(spec) -> dict:
    """ImageFile's fields that a part's header gives: the header itself, its display window and
    pixel aspect (part 0's, or the passes' part's: with_used_window)."""
    return {"spec": spec, "display_window": (spec.full_x, spec.full_y, spec.full_width, spec.full_height),
            "pixel_aspect": float(spec.get_float_attribute("PixelAspectRatio", 1.0))}


def with_used_window(image: ImageFile, layout: Layout) -> ImageFile:
    """The image as its passes see it: the data and display window of the parts the layout reads
    (GBufferError where those differ), so that a part no pass uses, an autocropped AOV or a
    cryptomatte of its own size, does not refuse the file (it had) nor lend its window. Where part 0
    is not among them, the first used part's header is `spec` (metadata carried to outputs, the
    recorded material table and space), its windows and pixel aspect the image's."""
    used = sorted({image.channels[n][0] for names in layout.passes.values() for n in names if n in image.channels})
    if not used or len(image.part_windows) < 2:
        return image
    windows = {image.part_windows[k] for k in used}
    if len(windows) > 1:
        listing = "; ".join(f"{image.parts[k] or f'part {k}'}: {w}x{h} at ({x}, {y})"
                            for k in used for x, y, w, h in [image.part_windows[k]])
        raise GBufferError(f"{image.path}: channels of unequal size (the passes' parts have different data "
                           f"windows: {listing}); all passes must cover the same pixels")
    if 0 in used:                     # part 0 (the beauty, usually) gives the header, as before
        return image
    # its header: its metadata too (phongcl:materials, phongcl:space, the camera's)
    return replace(image, data_window=image.part_windows[used[0]], **_header(image.part_specs[used[0]]))


BAND_BYTES = 4 << 20   # bytes of decoded pixels per band read: cache-sized, and below NumPy's 4 MiB
                       # huge-page threshold, so each band's buffer is reused rather than faulted in anew


def _band_rows(spec, nchannels: int) -> int:
    """Rows per band: whole chunks of the file (a scanline file's compression block, a tiled file's
    tile rows), about BAND_BYTES of float32 pixels."""
    chunk = spec.tile_height if spec.tile_width else max(1, spec.get_int_attribute("oiio:RowsPerChunk", 1))
    per_row = max(1, spec.width * nchannels * 4)
    return max(chunk, BAND_BYTES // per_row // chunk * chunk)


def read_pass_arrays(image: ImageFile, wanted: dict[str, tuple[str, ...]]) -> dict[str, np.ndarray]:
    """Read the named channels straight into one new float32 array per pass ((H, W) for one channel,
    (H, W, k) for k), band by band (see BAND_BYTES), so the file's interleaved pixels are never held
    whole and the passes come out contiguous. Half and float channels are converted to float32 as
    OpenImageIO converts them; 32-bit integer channels keep their values (exact up to 2^24)."""
    import OpenImageIO as oiio

    _, _, w, h = image.data_window
    out, groups = {}, {}
    for what, names in wanted.items():
        out[what] = np.empty((h, w) if len(names) == 1 else (h, w, len(names)), np.float32)
        for j, name in enumerate(names):
            sub, k = image.channels[name]
            stored = image.types.get(name, "float")
            groups.setdefault((sub, stored if stored in EXR_INTEGER_TYPES else "float"), []).append((what, j, k))
    inp = oiio.ImageInput.open(str(image.path))
    if inp is None:
        raise GBufferError(f"{image.path}: cannot read as an image: {oiio.geterror().strip()}")
    try:
        for (sub, fmt), targets in groups.items():
            spec = image.part_specs[sub]
            first = min(k for _, _, k in targets)
            count = max(k for _, _, k in targets) + 1 - first
            rows = _band_rows(spec, count)
            for y in range(0, h, rows):
                y_end = min(h, y + rows)
                if spec.tile_width:
                    band = inp.read_tiles(sub, 0, spec.x, spec.x + w, spec.y + y, spec.y + y_end, spec.z,
                                          spec.z + max(1, spec.depth), first, first + count, fmt)
                else:
                    band = inp.read_scanlines(sub, 0, spec.y + y, spec.y + y_end, spec.z, first, first + count, fmt)
                if band is None:
                    where = image.parts[sub] or f"part {sub}"
                    raise GBufferError(f"{image.path}: cannot read the pixels of {where}, rows {y}..{y_end - 1} "
                                       "(truncated or corrupt file): "
                                       f"{last_error_line(inp.geterror() or oiio.geterror(), 'read failed')}")
                band = np.asarray(band).reshape(y_end - y, w, count)
                for what, j, k in targets:            # assignment converts (float32 as is, integers exactly)
                    dest = out[what]
                    if dest.ndim == 2:
                        dest[y:y_end] = band[:, :, k - first]
                    else:
                        dest[y:y_end, :, j] = band[:, :, k - first]
        leftover = (inp.geterror() or "").strip()
    finally:
        inp.close()
    if leftover and "truncated" in leftover.lower():  # pragma: no cover - depends on the reader's wording
        raise GBufferError(f"{image.path}: truncated or corrupt file: {leftover.splitlines()[-1]}")
    return out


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


def _prefix_channels(names: set, base: str) -> list[str]:
    """The channels directly under a prefix (base.<suffix>, one level)."""
    return sorted(n for n in names if n.startswith(base + ".") and "." not in n[len(base) + 1:])


def bare_channel_parts(image: "ImageFile") -> dict[str, str]:
    """Bare channels (no '.') of a multi-part file that are one component of a vector its part
    holds whole (a "Pref" or "N" part's X Y Z, a part's R G B): name -> part name. Such a part is a
    vector layer of its own; a bare Z or A beside no such triple ("zdepth" holding Z, "Ci" holding
    R G B A: its A) stays the file's."""
    if len(image.parts) < 2:
        return {}
    bare = {}
    for name, (sub, _) in image.channels.items():
        if "." not in name:
            bare.setdefault(sub, set()).add(name)
    out = {}
    for name, (sub, _) in image.channels.items():
        if "." in name:
            continue
        if any(name in triple and set(triple) <= bare[sub] for triple in TRIPLES):
            out[name] = image.parts[sub]
    return out


def _detect_generic(names: set, part_of: dict | None = None) -> tuple[str, dict]:
    """part_of: bare_channel_parts. A one-channel pass is not taken from a bare component channel of
    another layer's part: a "Pref" (or "N") part's bare Z had been taken as the depth, which the
    "depth" part's Z (depth.Z) was; it is taken where the part is named for the pass (a "Z" part)."""
    part_of = part_of or {}
    passes = {}
    for what, bases in GENERIC_VECTOR.items():
        for base in bases:
            found = _find_vector(names, base)
            if found:
                passes[what] = found
                break
    for what, bases in GENERIC_SCALAR.items():
        own = {b.lower() for b in bases}
        usable = {n for n in names if n not in part_of or part_of[n].lower() in own}
        for base in bases:
            found = _find_scalar(usable, base) if "." not in base else ((base,) if base in usable else None)
            if found:
                passes[what] = found
                break
    canonical = bool(passes) and all(passes[w] == CANONICAL[w] for w in passes)
    if "specular" not in passes and all(c in names for c in CANONICAL["specular"]) and \
            all(passes[w] == CANONICAL[w] for w in passes):
        passes["specular"] = CANONICAL["specular"]
        canonical = True
    return ("canonical" if canonical else "arnold/nuke"), passes


def detect(names, *, layer: str | None = None, channels=None, source="<file>", part_of: dict | None = None) -> Layout:
    """The layout of a file with these channel names (see the module doc), with [gbuffer.channels]
    entries (a phongcl.scene.ChannelMap or dict) applied over the detected passes. part_of: a
    multi-part file's bare_channel_parts."""
    names = list(names)
    name_set = set(names)
    layers = blender_layers(names)
    layout = None
    if layers:
        if layer is None and len(layers) > 1:
            raise GBufferError(f"{source}: several view layers ({', '.join(layers)}): choose one with "
                         f"layer = \"...\" in [gbuffer] (phongcl inspect FILE: --layer NAME)")
        if layer is not None and layer not in layers:
            raise GBufferError(f"{source}: gbuffer.layer (inspect --layer): no view layer {layer!r}; the file has {', '.join(layers)}")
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
            raise GBufferError(f"{source}: gbuffer.layer (inspect --layer): no channels under {prefix!r} in the file")
        kind, passes = _detect_generic(inner)
        layout = Layout(kind, {w: tuple(prefix + c for c in chs) for w, chs in passes.items()}, layer=layer)
    else:
        kind, passes = _detect_generic(name_set, part_of)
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
    under = _prefix_channels(names, value)
    if want == 1 and found is not None and found[0] != value and len(under) > 1:
        # a one-channel pass named by the prefix of a vector (matid = "Normal"): which one is meant?
        raise GBufferError(f"{where}: expected one channel, but the prefix matches {len(under)} "
                           f"({', '.join(under)}): name the channel itself")
    if found is None:
        expected = (f"channels {value}.X/Y/Z, .R/G/B, .x/y/z, .r/g/b or .red/green/blue" if want == 3
                    else f"a channel {value} (or {value}.<suffix>)")
        raise GBufferError(f"{where}: expected {expected}; the file has {listing}")
    return found


def read_passes_and_types(image: ImageFile, layout: Layout) -> tuple[dict, dict]:
    """pass -> float32 array ((H, W) or (H, W, 3)), read from the file, and pass -> stored channel types."""
    passes = read_pass_arrays(image, layout.passes)
    types = {what: tuple(image.types.get(n, "float") for n in names) for what, names in layout.passes.items()}
    return passes, types


def read_npz(path: Path, channels=None) -> tuple[dict, Layout]:
    import zipfile

    if not zipfile.is_zipfile(path):
        raise GBufferError(f"{path}: not an .npz archive (a zip of .npy arrays, as numpy.savez writes)")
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
        if arr.dtype.kind not in "biuf":
            raise GBufferError(f"{path}: array {found[what][0]!r} ({what}) holds {arr.dtype} values: expected numbers")
        with np.errstate(over="ignore"):     # beyond float32: inf, counted and reported with the NaNs
            passes[what] = np.asarray(arr, np.float32)
    return passes, Layout("npz", found, explicit=tuple(explicit))


def read_passes(path: str | Path, spec=None) -> tuple[dict, dict]:
    """Read a G-buffer file's passes by its detected layout. Returns (passes, info) where info has
    "layout" (Layout), "types" (pass -> stored channel types), "image" (ImageFile, EXR etc.) and
    "owned" (True where every pass is a new array of its own, which the caller may overwrite)."""
    path = Path(path)
    layer = getattr(spec, "layer", None)
    channels = getattr(spec, "channels", None)
    if path.suffix.lower() == ".npz":
        passes, layout = read_npz(path, channels)
        types = {w: (str(np.asarray(a).dtype),) for w, a in passes.items()}
        return passes, {"layout": layout, "types": types, "image": None, "owned": False}
    image = read_image_file(path)
    layout = _without_shared_channels(detect(image.channels, layer=layer, channels=channels, source=path,
                                             part_of=bare_channel_parts(image)), image)
    image = with_used_window(image, layout)
    passes, types = read_passes_and_types(image, layout)
    return passes, {"layout": layout, "types": types, "image": image, "owned": True}
