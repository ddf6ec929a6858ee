"""G-buffers: the in-memory form, reading EXR/.npz files, and procedural ones.

In memory a G-buffer is a set of (H, W, ...) float32 arrays in one space (world or view):
P (position), N (normal; zero on background), optional albedo (kd per pixel), specular (ks per
pixel), matid (int32 material index), and alpha (coverage, 0 on background, 1 on hits).

Background rule (applied once, on load): a pixel is background where alpha is 0, or the depth is
>= 1e9 (renderers' finite sentinel, e.g. Blender's 1e10), <= 0 where P is rebuilt from the depth
(Mitsuba's no-hit value; no surface is seen at or behind the eye) or not finite (a 1/z pass,
gbuffer.depth = "inverse", is a distance first: its no-hit 0 an infinite one), or N is zero or
not finite,
or P is not finite. Background pixels get N = 0 and alpha = 0, which is all the kernels look at.
Pixels with a NaN in any pass are counted (`nan_pixels`) and become background.

Files: channels are picked by name, never by index, in the layout phongcl.layouts detects (Blender
multilayer, Arnold/Nuke, canonical, .npz, or an explicit [gbuffer.channels] table). Canonical EXR
channels: P.X P.Y P.Z, or Z (depth, rebuilt with the camera), N.X N.Y N.Z, optional albedo.R/G/B,
specular.R/G/B, matid, A. Half or float. Coverage and real-data rules: see finalize and face_viewer.
"""
from __future__ import annotations

import json
import weakref
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from .scene import IMAGE_SIZE_RULE, MAX_IMAGE_PIXELS, MIN_VECTOR_LENGTH, Camera, image_size_ok, GBufferSpec, Material, SceneError, parse_materials

INT32_FLOAT_LIMIT = np.float32(2**31 - 128)   # the largest float32 below 2^31

MATERIALS_ATTRIBUTE = "phongcl:materials"  # JSON material table in a written G-buffer's header
SPACE_ATTRIBUTE = "phongcl:space"          # "world" or "view": the space of a written G-buffer's P and N
DEPTH_SENTINEL = 1e9  # depth at or beyond this is background


class GBufferError(ValueError):
    """Bad G-buffer input: names the file and the pass."""


@dataclass
class GBuffer:
    position: np.ndarray                 # (H, W, 3) float32, `space`
    normal: np.ndarray                   # (H, W, 3) float32, `space`, zero on background
    alpha: np.ndarray                    # (H, W) float32 coverage
    space: str = "world"                 # "world" | "view": the space of position and normal
    albedo: np.ndarray | None = None     # (H, W, 3) kd per pixel
    specular: np.ndarray | None = None   # (H, W, 3) ks per pixel
    matid: np.ndarray | None = None      # (H, W) int32
    materials: tuple | None = None       # a procedural G-buffer's own material table
    source: str = "<memory>"
    nan_pixels: int = 0
    meta: dict = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return self.normal.shape[:2]

    @property
    def hit(self) -> np.ndarray:
        return self.alpha > 0


def _all_finite(a: np.ndarray) -> bool:
    """No NaN or inf in a float array. A NaN or inf anywhere makes the sum NaN or inf, so a finite
    sum settles it in one read-only pass; a non-finite sum (also a finite array whose sum
    overflows) is checked element by element."""
    if a.dtype.kind in "iub":
        return True
    with np.errstate(over="ignore", invalid="ignore"):
        total = np.add.reduce(a, axis=None)
    return bool(np.isfinite(total)) or bool(np.isfinite(a).all())


def _nonfinite_pixels(a: np.ndarray, nan_only: bool = False) -> np.ndarray | None:
    """Per pixel, whether a pass holds a NaN (nan_only: a depth's inf is its background sentinel) or
    another non-finite value; None when it holds none, which one read-only pass settles (_all_finite:
    the usual case; a per-pixel .any(-1) is slow)."""
    if _all_finite(a):
        return None
    nonfinite = np.isnan(a) if nan_only else ~np.isfinite(a)
    return nonfinite.any(-1) if nonfinite.ndim == 3 else nonfinite


def finalize(position, normal, *, space, alpha=None, depth=None, albedo=None, specular=None, matid=None,
             materials=None, source="<memory>", meta=None, inplace=False, depth_gives_position=False) -> GBuffer:
    """Apply the background and coverage rules and return a GBuffer of float32/int32 arrays.

    Coverage (renderers average Normal and colour passes over a pixel's samples, misses counting 0,
    but keep one sample of Position/Depth/Index -- Blender Cycles does):
    - 0 < alpha < 1: N is renormalised (every surface N is made unit), albedo and specular are
      divided by alpha (un-premultiplied); the shaded colour is composited with alpha at output.
    - such an edge pixel whose single-sample P/depth missed (depth >= 1e9, or <= 0 without a P pass, or P = 0 with no depth
      pass) takes P, and its material id, from its 8-neighbour surface pixel with the largest alpha
      (none: background).
    Non-finite values are counted per pass in meta["nan_by_pass"] (depth: NaN only; an infinite
    depth is a background sentinel) and those pixels become background.

    inplace=True says the passes are the caller's to overwrite (a reader's new arrays, one per
    pass): the G-buffer's arrays are then those arrays, cleaned in place. Otherwise each pass is
    copied first and the caller's arrays are left as they were. Why: in a fresh process every new
    array's pages are faulted in on first touch, which on the 1080p EXR of the end-to-end case
    cost more than the arithmetic (bench/RESULTS.md, end to end).
    """
    if np.ndim(normal) != 3 or np.shape(normal)[2] != 3:
        raise GBufferError(f"{source}: pass normal has shape {np.shape(normal)}, expected (height, width, 3)")
    h, w = np.shape(normal)[:2]
    if h * w > MAX_IMAGE_PIXELS:
        raise GBufferError(f"{source}: {w}x{h} is {h * w} pixels: expected at most {MAX_IMAGE_PIXELS} (the kernels "
                           "index elements with 32-bit integers)")
    # a one-channel pass stored as (H, W, 1) is the same pass
    alpha, depth, matid = (a[..., 0] if a is not None and np.shape(a) == (h, w, 1) else a for a in (alpha, depth, matid))
    for name, arr, tail in (("position", position, (3,)), ("normal", normal, (3,)), ("albedo", albedo, (3,)),
                            ("specular", specular, (3,)), ("matid", matid, ()), ("alpha", alpha, ()),
                            ("depth", depth, ())):
        if arr is not None and np.shape(arr) != (h, w) + tail:
            if np.shape(arr)[:2] == (h, w):          # the size is right: the channel count is not
                got = np.shape(arr)[2] if np.ndim(arr) == 3 else 1
                raise GBufferError(f"{source}: pass {name} has {got} channel(s) per pixel, expected "
                                   f"{tail[0] if tail else 1}")
            raise GBufferError(f"{source}: pass {name} has shape {np.shape(arr)}, expected {(h, w) + tail}: "
                               "all passes must have the same size")

    def own(a, dtype=np.float32):
        """The pass as a C-contiguous array of dtype (None: its own; ids keep their precision, a
        float32 pass holds whole numbers exactly up to 2^24) that this function may overwrite."""
        if a is None:
            return None
        a = np.asarray(a)
        dtype = a.dtype if dtype is None else dtype
        if inplace and a.dtype == dtype and a.flags.c_contiguous and a.flags.writeable:
            return a
        return np.array(a, dtype=dtype, order="C")

    position, normal = own(position), own(normal)
    alpha, albedo, specular = own(alpha), own(albedo), own(specular)
    matid = own(matid, dtype=None)
    bad = np.zeros((h, w), bool)
    nan_by_pass = {}
    for name, arr in (("position", position), ("normal", normal), ("albedo", albedo), ("specular", specular),
                      ("matid", matid), ("alpha", alpha), ("depth", depth)):
        if arr is None:
            continue
        # as stored: a float64 copy of each pass cost ~0.1 s at 1080p
        nonfinite = _nonfinite_pixels(np.asarray(arr), nan_only=name == "depth")
        if nonfinite is None:
            continue
        if nonfinite.any():
            nan_by_pass[name] = int(nonfinite.sum())
        bad |= nonfinite
    nan_pixels = int(bad.sum())
    if nan_pixels:                                   # NaN -> 0, inf -> the largest float (those pixels are background)
        for arr in (normal, alpha, albedo, specular, matid):
            if arr is not None and arr.dtype.kind == "f":
                np.nan_to_num(arr, copy=False)
    cover = np.ones((h, w), np.float32) if alpha is None else np.clip(alpha, 0, 1, out=alpha)
    if depth is not None:
        depth = np.asarray(depth)

    # Two passes over bands of rows (see _row_bands: a band's vectors stay in the L2 cache, and the
    # band-sized scratch is reused): the surface and missed masks first, since the edge rule between
    # the passes reads 8-neighbours; then the clean-up, |N| computed again (cheaper than keeping it).
    surface = np.empty((h, w), bool)
    missed = np.zeros((h, w), bool)
    scratch = _BandScratch(w)
    for rows in _row_bands(h, w):
        n_len = scratch.n_len(normal[rows])
        c = cover[rows]
        surface[rows] = ~bad[rows] & (c > 0) & (n_len > 0)
        if depth is not None:
            dep = np.asarray(depth[rows], np.float64)   # a half depth cannot hold 1e9, its float64 can
            missed[rows] = ~np.isfinite(dep) | (dep >= DEPTH_SENTINEL)
            if depth_gives_position:             # P rebuilt from it: at or behind the eye is no surface
                missed[rows] |= dep <= 0         # (beside a P pass a signed view-z depth is legitimate)
        elif alpha is not None:                      # P = 0 only matters where coverage is fractional
            partial = (c > 0) & (c < 1)              # (elsewhere `missed` is never read)
            if partial.any():
                missed[rows][partial] = ~position[rows][partial].any(axis=-1)
    if nan_pixels:
        position[bad] = 0
    edge = surface & missed & (cover < 1)
    edge_filled = 0
    if edge.any():                                   # take P (and the id) from the best 8-neighbour
        donor = surface & ~missed
        best = np.full((h, w), -1.0, np.float32)
        pad_cover = np.pad(np.where(donor, cover, -1.0), 1, constant_values=-1.0)
        pad_pos = np.pad(position, ((1, 1), (1, 1), (0, 0)))
        # the material id is a single-sample pass too (Blender's IndexMA): a missed centre sample's
        # 0 had shaded such edge pixels with material 0, up to 80 8-bit codes off their neighbours
        pad_id = np.pad(matid, 1) if matid is not None else None
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dy == dx == 0:
                    continue
                c = pad_cover[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
                take = edge & (c > best)
                best = np.where(take, c, best)
                position[take] = pad_pos[1 + dy:1 + dy + h, 1 + dx:1 + dx + w][take]
                if pad_id is not None:
                    matid[take] = pad_id[1 + dy:1 + dy + h, 1 + dx:1 + dx + w][take]
        edge_filled = int((edge & (best > 0)).sum())
        missed = missed & ~(edge & (best > 0))
    surface &= ~missed
    bad = ~surface
    fractional = surface & (cover < 1)
    ids = None
    if matid is not None and matid.dtype != np.int32 and matid.size:
        _check_id_range(matid, surface, source)
    if matid is not None:                            # whole numbers, rounded in the pass's own precision;
        if matid.dtype.kind == "f" and matid.dtype.itemsize == 4:   # a float32 pass becomes int32 in its own
            ids = matid.view(np.int32)               # memory (NumPy's copyto handles the overlap)
        else:
            ids = matid if matid.dtype == np.int32 else np.empty((h, w), np.int32)
    for rows in _row_bands(h, w):
        # float32 throughout, in place; a surface pixel has |N| > 0, so one scale (1/|N| there, 0
        # elsewhere) normalises N and zeroes the background
        band_bad, band_surface = bad[rows], surface[rows]
        n = normal[rows]
        inv_len = scratch.n_len(n)
        np.divide(np.float32(1), inv_len, out=inv_len, where=band_surface)
        inv_len[band_bad] = 0
        mask = scratch.mask(band_surface)            # surface as 0/1: a float32 factor (a bool one took 2x as long)
        pos = position[rows]
        for k in range(3):                           # per channel: faster than one broadcast product
            np.multiply(n[..., k], inv_len, out=n[..., k])
            np.multiply(pos[..., k], mask, out=pos[..., k])   # finite by now: background -> (+-)0
        cover[rows][band_bad] = 0
        for colour in (albedo, specular):            # averaged colour / coverage = the surface's colour
            if colour is not None:
                a = colour[rows]
                frac = fractional[rows]
                if frac.any():
                    np.divide(a, cover[rows][..., None], out=a, where=frac[..., None])
                a[band_bad] = 0
        if ids is not None:
            m = matid[rows]
            if m.dtype.kind not in "iub":
                np.rint(m, out=m)
                # beyond int32 the cast is undefined (and warns): such ids become the extreme float32s
                # inside int32, which the materials check then reports
                np.clip(m, -INT32_FLOAT_LIMIT, INT32_FLOAT_LIMIT, out=m)
            np.copyto(ids[rows], m, casting="unsafe")
            ids[rows][band_bad] = 0
    meta = dict(meta or {})
    meta.update(nan_by_pass=nan_by_pass, edge_filled=edge_filled, fractional_pixels=int(fractional.sum()))
    return mark_checked(GBuffer(position=position, normal=normal, alpha=cover, space=space, albedo=albedo,
                                 specular=specular, matid=ids, materials=materials, source=str(source),
                                 nan_pixels=nan_pixels, meta=meta))


#: each pass's per-pixel shape: what shading.shade checks of a GBuffer it is given (check_gbuffer)
PASS_TAILS = {"position": (3,), "normal": (3,), "alpha": (), "albedo": (3,), "specular": (3,), "matid": ()}


#: GBuffers check_gbuffer found clean: id(gb) -> (a weak reference to it, its pass arrays then; a
#: pass assigned since makes it look again); an entry goes with its GBuffer. Per object, not per
#: set of arrays (a registry keyed by the arrays had let a new GBuffer of arrays changed in place
#: through: a pixel shaded by the kernels and background in the reference), and outside the object
#: (in its __dict__ the mark had travelled with copies and broken GBuffer(**vars(gb))).
_CHECKED: dict[int, tuple] = {}


def _passes(gb: GBuffer) -> tuple:
    return tuple(getattr(gb, name) for name in PASS_TAILS)


def mark_checked(gb: GBuffer) -> GBuffer:
    """Record that gb's passes, these very arrays, keep check_gbuffer's rules (finalize's and
    procedural's output does by construction, and so do rows of a checked G-buffer, the rules being
    per pixel), so shading this GBuffer again checks nothing (a relighting loop's second call)."""
    key = id(gb)
    try:
        ref = weakref.ref(gb, lambda _ref, key=key: _CHECKED.pop(key, None))
    except TypeError:                                # an object without weak references: not kept
        return gb
    _CHECKED[key] = (ref, _passes(gb))
    return gb


def _is_checked(gb: GBuffer) -> bool:
    entry = _CHECKED.get(id(gb))
    return entry is not None and entry[0]() is gb and all(a is b for a, b in zip(entry[1], _passes(gb)))


def check_gbuffer(gb: GBuffer) -> GBuffer:
    """gb as the kernels read it, for a GBuffer that did not come from finalize (one built in
    Python, or changed with dataclasses.replace or by assigning a pass): every pass an array of the
    normal pass's size, float passes float32 and ids int32 (converted where they are not: a float32
    id pass uploaded as int32 bytes, or a position pass smaller than the image, had the kernels read
    garbage or past the arrays), and the files' background rule (_background_rule). Returns gb
    itself when nothing needs changing, else a GBuffer of new arrays (the caller's are never
    written); GBufferError names the pass. Checked once per GBuffer object (mark_checked): values
    changed in place inside a GBuffer already shaded are not checked again, and a new GBuffer
    (dataclasses.replace, copy.copy) is checked afresh, ~10-20 ms at 1080p. A G-buffer that needs converting or
    fixing is checked on each call: keep the returned one, `gb = check_gbuffer(gb)`, to check it once."""
    if _is_checked(gb):
        return gb
    changes = {name: np.asarray(getattr(gb, name)) for name in PASS_TAILS    # lists and other array-likes
               if getattr(gb, name) is not None and not isinstance(getattr(gb, name), np.ndarray)}
    if changes:
        gb = replace(gb, **changes)
    n = gb.normal
    if n.ndim != 3 or n.shape[2] != 3:
        raise GBufferError(f"{gb.source}: pass normal has shape {np.shape(n)}, expected (height, width, 3)")
    h, w = n.shape[:2]
    for name, tail in PASS_TAILS.items():
        a = getattr(gb, name)
        if a is None:
            continue
        if a.shape != (h, w) + tail:
            raise GBufferError(f"{gb.source}: pass {name} has shape {np.shape(a)}, expected {(h, w) + tail} "
                               "(the normal pass's size)")
        if name != "matid" and a.dtype != np.float32:
            if a.dtype.kind not in "fiu":
                raise GBufferError(f"{gb.source}: pass {name} has dtype {a.dtype}, expected numbers (float32)")
            changes[name] = a.astype(np.float32)
    ids = gb.matid
    if ids is not None and ids.dtype != np.int32:
        if ids.dtype.kind not in "fiub":
            raise GBufferError(f"{gb.source}: pass matid has dtype {ids.dtype}, expected integers (int32)")
        if ids.dtype.kind == "f":
            if ids.size and not np.isfinite(ids).all():
                raise GBufferError(f"{gb.source}: pass matid has NaN or infinite values, expected material indices")
            ids = np.rint(ids)
        if ids.size:
            _check_id_range(ids, gb.alpha > 0 if gb.alpha is not None else np.ones(ids.shape, bool), gb.source)
        changes["matid"] = ids.astype(np.int32)
    # the result is clean either way: a caller that keeps a fixed or converted one checks it no more
    return mark_checked(_background_rule(replace(gb, **changes) if changes else gb))


def _background_rule(gb: GBuffer) -> GBuffer:
    """finalize's background rule for a GBuffer built in Python: a pixel is surface where alpha > 0,
    N != 0 and no pass holds NaN or inf there; every other pixel gets N = 0 and alpha = 0. Why: the
    kernels' one background test is N = 0 and the reference's is alpha = 0 (a pixel with alpha 0 and a
    normal had been shaded by the kernels, with its unchecked material id read past the table, and
    left as background by the reference). N and alpha are copied where a pixel changes; nan_pixels
    counts the pixels with a non-finite value (their number for --strict, as a file's).
    The usual G-buffer needs no change, which a few whole-array passes settle (|N|^2 as the kernels
    square it, against the coverage); only one that fails them is looked at pixel by pixel."""
    return gb if _keeps_background_rule(gb) else _apply_background_rule(gb)


def _apply_background_rule(gb: GBuffer) -> GBuffer:
    """_background_rule pixel by pixel (gb itself where no pixel changes)."""
    h, w = gb.shape
    bad = np.zeros((h, w), bool)
    for name in PASS_TAILS:
        nonfinite = _nonfinite_pixels(getattr(gb, name)) if getattr(gb, name) is not None else None
        if nonfinite is not None:
            bad |= nonfinite
    bits = np.ascontiguousarray(gb.normal).view(np.uint32) & np.uint32(0x7FFFFFFF)   # |x| as ordered bits
    largest = np.maximum(np.maximum(bits[..., 0], bits[..., 1]), bits[..., 2])
    has_normal = largest != 0
    alpha = gb.alpha
    surface = has_normal & ~bad if alpha is None else has_normal & (alpha > 0) & ~bad
    change = ~surface & (has_normal if alpha is None else has_normal | (alpha != 0))
    # the kernels square N in float32: outside these lengths |N|^2 overflows or flushes to 0 there
    odd = surface & ((largest < _NORMAL_TINY) | (largest > _NORMAL_HUGE))
    if not change.any() and not odd.any():
        return gb
    normal = gb.normal.copy()
    normal[change] = 0.0
    if odd.any():                                    # renormalised here, in float64, as finalize does
        n = normal[odd].astype(np.float64)
        normal[odd] = n / np.linalg.norm(n, axis=-1, keepdims=True)
    fixed = {"normal": normal, "nan_pixels": max(gb.nan_pixels, int(bad.sum()))}
    if alpha is not None and change.any():
        fixed["alpha"] = np.where(change, np.float32(0), alpha)
    return replace(gb, **fixed)


#: the largest |component| of a normal the kernels take as it is: the fast kernel's rsqrt_accurate
#: needs |N|^2 >= 1e-30 (kernels/fast_math.h), float32 |N|^2 overflows above ~1.8e19; outside,
#: the host renormalises it (1e-17 had been mis-shaded by the fast kernel)
NORMAL_COMPONENT_RANGE = (1e-14, 1e18)
_NORMAL_TINY, _NORMAL_HUGE = (int(np.float32(v).view(np.uint32)) for v in NORMAL_COMPONENT_RANGE)


def _keeps_background_rule(gb: GBuffer) -> bool:
    """True when gb certainly needs no change from _background_rule: every float pass finite, |N|^2
    (float32, as the kernels form it) finite and within [3e-28, 1e36] (NORMAL_COMPONENT_RANGE: a
    normal below it has every component under 1e-14) exactly where alpha > 0 and 0 elsewhere, alpha
    >= 0. False sends it to the pixel-by-pixel look (NaN or inf, disagreeing passes, extreme
    lengths, negative alpha, or no alpha). (A background pixel whose N is so short that |N|^2
    underflows to 0 passes with its N: the kernels see |N|^2 = 0 too, and the reference alpha 0.)"""
    if gb.alpha is None or gb.normal.size == 0:
        return False
    n = gb.normal
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        n2 = n[..., 0] * n[..., 0]
        n2 += n[..., 1] * n[..., 1]
        n2 += n[..., 2] * n[..., 2]
        if not n2.max() <= 1e36:                     # NaN, inf or huge normals
            return False
        has_normal = n2 > 0                          # (a normal so short that n2 underflows: per pixel)
        if not np.array_equal(has_normal, gb.alpha > 0) or not gb.alpha.min() >= 0:
            return False
        if not n2.min(where=has_normal, initial=np.inf) >= 3e-28:   # short normals: renormalised
            return False
    return all(_all_finite(a) for a in (gb.position, gb.alpha, gb.albedo, gb.specular) if a is not None)


def _check_id_range(matid: np.ndarray, surface: np.ndarray, source) -> None:
    """Refuse surface ids beyond int32 (the kernels' type) with the values as stored: cast to int32 an
    int64 id wraps (2^32 + 1 -> 1, a valid material) and a float one would read as the clamp."""
    limit = 2**31 - 1
    if int(np.floor(matid.min())) >= -limit - 1 and int(np.ceil(matid.max())) <= limit:   # the usual case
        return
    hits = matid[surface]
    if hits.size and (hits.min() < -limit - 1 or hits.max() > limit):
        low, high = (int(v) if float(v).is_integer() else float(v) for v in (hits.min(), hits.max()))
        raise GBufferError(f"{source}: pass matid has values {low}..{high} on surface pixels: expected "
                           f"material indices, which the kernels hold as int32 (up to {limit})")


BAND_VECTOR_BYTES = 1 << 20     # one (rows, W, 3) float32 band of a vector pass: well inside a 2 MiB L2


def _band_height(w: int) -> int:
    """Rows per band: about BAND_VECTOR_BYTES of an (H, W, 3) float32 pass."""
    return max(1, BAND_VECTOR_BYTES // max(1, 12 * w))


def _row_bands(h: int, w: int):
    """Row slices of _band_height(w) rows covering h rows."""
    rows = _band_height(w)
    return [slice(y, min(h, y + rows)) for y in range(0, h, rows)]


class _BandScratch:
    """Band-sized float32 buffers, allocated once per finalize (fresh memory is what costs here)."""

    def __init__(self, w: int):
        rows = _band_height(w)
        self._a = np.empty((rows, w), np.float32)
        self._b = np.empty((rows, w), np.float32)
        self._c = np.empty((rows, w), np.float32)

    def n_len(self, n: np.ndarray) -> np.ndarray:
        """|N| of a band: (x^2 + y^2) + z^2, then the square root, in buffer a (b is scratch). A band
        whose squares overflow float32 (|N| above ~1.8e19: finite, so a surface) is measured again
        with hypot, 4x slower, so that such a normal is renormalised rather than made 0. (Below
        ~1e-22 the squares underflow: such a normal counts as zero, background.)"""
        rows = n.shape[0]
        out, tmp = self._a[:rows], self._b[:rows]
        with np.errstate(over="ignore"):
            np.square(n[..., 0], out=out)
            np.square(n[..., 1], out=tmp)
            out += tmp
            np.square(n[..., 2], out=tmp)
            out += tmp
        np.sqrt(out, out=out)
        if out.size and np.isinf(out.max()):
            np.hypot(n[..., 0], n[..., 1], out=out)
            np.hypot(out, n[..., 2], out=out)
        return out

    def mask(self, surface: np.ndarray) -> np.ndarray:
        out = self._c[:surface.shape[0]]
        np.copyto(out, surface)
        return out


def face_viewer(gb: GBuffer, eye) -> int:
    """Interpolated shading normals can face slightly away from the eye (N.V < 0) at smooth
    silhouettes. Rule: where -0.25 <= N.V < 0, N is bent to the silhouette, N <- normalize(N - (N.V) V),
    so N.V = 0; where N.V < -0.25 (a back face seen from behind) N is flipped. gb.normal is changed
    in place. Returns the count."""
    eye = np.asarray(eye, np.float32)
    h, w = gb.shape
    # the sign of N.(eye - P) needs no unit V: summed channel by channel in band-sized buffers (see
    # _row_bands), not through an (H, W, 3) eye - P (fresh memory costs more than the arithmetic here)
    away = np.empty((h, w), bool)
    n_dot_v = np.empty((_band_height(w), w), np.float32)
    term = np.empty_like(n_dot_v)
    for rows in _row_bands(h, w):
        dot, t = n_dot_v[:rows.stop - rows.start], term[:rows.stop - rows.start]
        p, n = gb.position[rows], gb.normal[rows]
        np.subtract(eye[0], p[..., 0], out=dot)
        dot *= n[..., 0]
        for k in (1, 2):
            np.subtract(eye[k], p[..., k], out=t)
            t *= n[..., k]
            dot += t
        np.less(dot, 0, out=away[rows])
    away &= gb.hit
    count = 0
    if away.any():                                   # a few silhouette pixels: worked on alone
        n = gb.normal[away].astype(np.float64)
        v = eye - gb.position[away].astype(np.float64)
        v /= np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), MIN_VECTOR_LENGTH)
        ndv = np.einsum("ki,ki->k", n, v)
        bent = n - ndv[:, None] * v
        bent /= np.maximum(np.linalg.norm(bent, axis=-1, keepdims=True), MIN_VECTOR_LENGTH)
        fixed = np.where((ndv < -0.25)[:, None], -n, bent)
        still = ndv < 0
        gb.normal[away] = np.where(still[:, None], fixed, n).astype(np.float32)
        count = int(still.sum())
    gb.meta["faced_viewer"] = count
    return count


def nan_report(gb: GBuffer, strict: bool = False) -> str | None:
    """A one-line report of the pixels with NaN/inf (they became background), or None; strict: as
    the error of --strict, which shades nothing."""
    if not gb.nan_pixels:
        return None
    per = ", ".join(f"{k} {v}" for k, v in gb.meta.get("nan_by_pass", {}).items())
    what = "--strict makes them an error" if strict else "they are shaded as background"
    return f"{gb.source}: {gb.nan_pixels} pixel(s) with NaN or inf values ({per}); {what}"


def position_from_depth(depth: np.ndarray, camera: Camera, space: str, kind: str, window=None,
                        pixel_aspect: float = 1.0) -> np.ndarray:
    """Rebuild P from a depth pass: planar depth t gives P_view = t * (x tan_x, y tan_y, -1); radial
    depth is the distance along the unit ray. Returned in `space` (world uses the camera matrix).
    window: (x, y, full_x, full_y, full_width, full_height) when the pixels are an EXR data window
    inside a larger display window (the camera's frame is the display window); pixel_aspect: the
    file's pixel width / height."""
    h, w = depth.shape
    if window is None:
        rays = camera.view_rays(w, h, pixel_aspect)
    else:
        x0, y0, fx, fy, fw, fh = window
        rays = camera.view_rays(w, h, pixel_aspect, (x0 - fx, y0 - fy, fw, fh))
    if kind == "radial":
        rays = rays / np.linalg.norm(rays, axis=-1, keepdims=True)
    d = np.where(np.isfinite(depth) & (depth < DEPTH_SENTINEL), depth, 0.0)
    p_view = rays * d[..., None]
    if space == "view":
        return p_view
    m = camera.world_from_camera()
    return p_view @ m[:3, :3].T + m[:3, 3]


# --- files ----------------------------------------------------------------------------------

CANONICAL = {
    "position": ("P.X", "P.Y", "P.Z"),
    "normal": ("N.X", "N.Y", "N.Z"),
    "albedo": ("albedo.R", "albedo.G", "albedo.B"),
    "specular": ("specular.R", "specular.G", "specular.B"),
    "depth": ("Z",),
    "matid": ("matid",),
    "alpha": ("A",),
}


def load_passes(passes: dict, spec: GBufferSpec, camera: Camera | None, source, window=None,
                meta=None, pixel_aspect: float = 1.0, inplace: bool = False) -> GBuffer:
    """Build a GBuffer from named passes (position or depth, normal, optional ones).
    camera None means the scene has no [camera]: allowed only for a view-space position pass.
    inplace: the passes are the caller's to overwrite (see finalize)."""
    normal = passes.get("normal")
    if normal is None:
        raise GBufferError(f"{source}: no normal pass in the G-buffer: expected N.X/Y/Z (or <ViewLayer>.Normal.X/Y/Z, "
                           "or gbuffer.channels.normal)")
    position, depth = passes.get("position"), passes.get("depth")
    kind = spec.depth
    if depth is not None and kind == "inverse":     # 1/z (Nuke's ScanlineRender): the planar distance, 0 no hit
        inverse = np.asarray(depth, np.float32)
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            # no hit (0, negative or infinite 1/z) as an infinite distance: background, and a missed
            # sample for the edge repair also beside a P pass (as 0 it had been one only without P)
            depth = np.where((inverse > 0) & np.isfinite(inverse), np.float32(1.0) / inverse,
                             np.where(np.isnan(inverse), np.float32(np.nan), np.float32(np.inf))).astype(np.float32)
        kind = "planar"
    if position is None:
        if depth is None:
            raise GBufferError(f"{source}: neither a position pass (P) nor a depth pass (Z)")
        if camera is None:
            raise GBufferError(f"{source}: a depth pass (no position pass) needs the camera to rebuild P: add a "
                               "[camera] table to the scene (position/look_at/up + fov_y, matrix, or focal_length)")
        if np.shape(depth) != np.shape(normal)[:2]:
            raise GBufferError(f"{source}: pass depth has shape {np.shape(depth)}, expected {np.shape(normal)[:2]}: "
                               "all passes must have the same size")
        position = position_from_depth(np.asarray(depth, np.float64), camera, spec.space, kind, window,
                                       pixel_aspect)
    elif camera is None and spec.space == "world":
        raise GBufferError(f"{source}: a world-space position pass needs the camera (V = normalize(eye - P)): add a "
                           "[camera] table to the scene (position/look_at/up, or matrix)")
    gb = finalize(position, normal, space=spec.space, alpha=passes.get("alpha"), depth=depth,
                  albedo=passes.get("albedo"), specular=passes.get("specular"), matid=passes.get("matid"),
                  source=source, meta=meta, inplace=inplace, depth_gives_position=passes.get("position") is None)
    eye = np.zeros(3) if spec.space == "view" or camera is None else camera.world_from_camera()[:3, 3]
    face_viewer(gb, eye)
    return gb


def read_gbuffer(path: str | Path, spec: GBufferSpec, camera: Camera | None) -> GBuffer:
    """Read a G-buffer file (.exr, any multi-part EXR, or .npz) in the layout phongcl.layouts detects
    (Blender, Arnold/Nuke, canonical, or [gbuffer.channels]). meta holds "layout", "types" (stored
    channel types per pass) and "image" (the file's header, for outputs)."""
    from .layouts import read_passes

    path = Path(path)
    if not path.is_file():
        raise GBufferError(f"{path}: G-buffer file not found")
    passes, info = read_passes(path, spec)
    image = info["image"]
    recorded = image.spec.getattribute(SPACE_ATTRIBUTE) if image is not None and image.spec is not None else None
    if recorded and recorded != spec.space:       # written by write_gbuffer_exr: its P and N are in that space
        raise GBufferError(f"{path}: the file records {SPACE_ATTRIBUTE} = {recorded!r}, but gbuffer.space is "
                           f"{spec.space!r} (the default where [gbuffer] does not set it): expected "
                           f"space = \"{recorded}\" in [gbuffer]")
    window = None if image is None else (image.data_window[:2] + image.display_window)
    gb = load_passes(passes, spec, camera, path, window=window, meta=info,
                     pixel_aspect=1.0 if image is None else image.pixel_aspect, inplace=info["owned"])
    stored = image.spec.getattribute(MATERIALS_ATTRIBUTE) if image is not None and image.spec is not None else None
    if stored:  # a table written by write_gbuffer_exr (procedural G-buffers carry one)
        try:
            raw = json.loads(stored)
        except ValueError as exc:
            raise GBufferError(f"{path}: header attribute {MATERIALS_ATTRIBUTE}: expected a JSON list of "
                               f"materials ({exc})") from None
        try:                                         # checked as a scene file's [[materials]] are
            gb.materials = parse_materials(raw, f"{path}: header attribute", where=MATERIALS_ATTRIBUTE)
        except SceneError as exc:
            raise GBufferError(str(exc)) from None
    return gb


def check_gbuffer_output(path: str | Path) -> Path:
    """Fail before any work unless `path` can take a G-buffer: an .exr in an existing folder."""
    from .images import OutputError, output_folder

    path = Path(path)
    output_folder(path)
    if path.suffix.lower() != ".exr":
        raise OutputError(f"{path}: -o: a G-buffer is written as OpenEXR: expected a .exr file, "
                          f"got {path.suffix or 'no extension'}")
    return path


def write_gbuffer_exr(gb: GBuffer, path: str | Path) -> None:
    """Write a G-buffer with canonical channel names (float32 EXR), atomically (check_gbuffer_output's
    rules). Its own material table (procedural G-buffers) goes into the header, so the file shades as
    the procedural one does."""
    from .images import write_channels

    check_gbuffer_output(path)
    h, w = gb.shape
    planes, names = [gb.position, gb.normal], list(CANONICAL["position"] + CANONICAL["normal"])
    for what in ("albedo", "specular"):
        if getattr(gb, what) is not None:
            planes.append(getattr(gb, what))
            names += CANONICAL[what]
    if gb.matid is not None:
        planes.append(gb.matid[..., None].astype(np.float32))
        names += ["matid"]
    planes.append(gb.alpha[..., None])
    names += ["A"]
    attributes = {SPACE_ATTRIBUTE: gb.space}
    if gb.materials:
        attributes[MATERIALS_ATTRIBUTE] = json.dumps([asdict(m) for m in gb.materials])
    write_channels(path, np.concatenate(planes, axis=-1).astype(np.float32), names, attributes=attributes)


# --- procedural -----------------------------------------------------------------------------

@dataclass(frozen=True)
class ProceduralLayout:
    spheres: np.ndarray          # (n, 4) centre xyz, radius (world)
    sphere_mat: np.ndarray       # (n,) int32
    planes: np.ndarray           # (m, 4) unit normal, offset (n.P = offset)
    plane_mat: np.ndarray        # (m,) int32
    materials: tuple


def procedural_layout(name: str, seed: int = GBufferSpec.seed) -> ProceduralLayout:
    """Geometry and materials of a procedural G-buffer (world space, +Y up, ground at y = -1).

    spheres: 24 spheres, radius 0.3..0.9, centres x in [-6, 6], z in [-14, -4], resting on the
        ground; kd per sphere, ks 0.2..0.8, shininess one of 8, 32, 128, 256. Material 0 is the ground.
    plane: the ground alone.
    studio: a sphere (r = 1) on the floor before a wall at z = -10.
    """
    ground = Material(ka=(1.0, 1.0, 1.0), kd=(0.5, 0.5, 0.5), ks=(0.1, 0.1, 0.1), shininess=8.0)
    floor = np.array([[0.0, 1.0, 0.0, -1.0]])
    if name == "spheres":
        rng = np.random.default_rng(seed)
        n = 24
        radius = rng.uniform(0.3, 0.9, n)
        x = rng.uniform(-6.0, 6.0, n)
        z = rng.uniform(-14.0, -4.0, n)
        spheres = np.stack([x, -1.0 + radius, z, radius], axis=-1)
        kd = rng.uniform(0.1, 0.9, (n, 3))
        ks = rng.uniform(0.2, 0.8, n)
        ns = rng.choice([8.0, 32.0, 128.0, 256.0], n)
        mats = (ground,) + tuple(Material(ka=tuple(kd[k]), kd=tuple(kd[k]), ks=(ks[k],) * 3, shininess=float(ns[k]))
                                 for k in range(n))
        return ProceduralLayout(spheres, np.arange(1, n + 1, dtype=np.int32), floor, np.zeros(1, np.int32), mats)
    if name == "plane":
        return ProceduralLayout(np.zeros((0, 4)), np.zeros(0, np.int32), floor, np.zeros(1, np.int32), (ground,))
    if name == "studio":
        wall = np.array([[0.0, 0.0, 1.0, -10.0]])
        mats = (ground, Material(kd=(0.7, 0.7, 0.7), ks=(0.05, 0.05, 0.05), shininess=8.0),
                Material(kd=(0.7, 0.15, 0.1), ks=(0.6, 0.6, 0.6), shininess=64.0))
        return ProceduralLayout(np.array([[0.0, 0.0, -6.0, 1.0]]), np.array([2], np.int32),
                                np.concatenate([floor, wall]), np.array([0, 1], np.int32), mats)
    raise GBufferError(f"unknown procedural G-buffer {name!r}: expected spheres, plane or studio")


def procedural(name: str, width: int, height: int, camera: Camera | None = None, seed: int = GBufferSpec.seed,
               device=None) -> GBuffer:
    """Ray-cast a procedural G-buffer on the device (world space)."""
    import pyopencl as cl

    from .fast import FAST_PACK          # here: phongcl.fast imports this module
    from .runtime import get_runtime

    camera = camera or Camera()
    layout = procedural_layout(name, seed)
    rt = get_runtime(device)
    raycast = rt.kernel("gbuffer.cl", "raycast")
    m = camera.world_from_camera().astype(np.float32)
    tx, ty = camera.tan_half_fov(width, height)

    def const(a, dtype):
        a = np.ascontiguousarray(a, dtype=dtype)
        return rt.buffer(a if a.size else np.zeros(4, dtype))

    planes = np.empty((6, height, width), np.float32)
    matid = np.empty((height, width), np.int32)
    if rt.shares_host_memory:      # the kernel writes into the arrays: no second 32 B per pixel to fill and copy
        planes_buf, matid_buf = rt.wrap(planes, writable=True), rt.wrap(matid, writable=True)
    else:
        planes_buf, matid_buf = rt.empty(planes.nbytes), rt.empty(matid.nbytes)
    raycast(rt.queue, (-(-width // FAST_PACK), height), None, m[0], m[1], m[2], np.float32(tx), np.float32(ty),
                 np.int32(width), np.int32(height),
                 const(layout.spheres, np.float32), const(layout.sphere_mat, np.int32), np.int32(len(layout.spheres)),
                 const(layout.planes, np.float32), const(layout.plane_mat, np.int32), np.int32(len(layout.planes)),
                 planes_buf, matid_buf)
    if rt.shares_host_memory:
        rt.sync(planes_buf, planes)
        rt.sync(matid_buf, matid)
    else:
        cl.enqueue_copy(rt.queue, planes, planes_buf)
        cl.enqueue_copy(rt.queue, matid, matid_buf)
        rt.queue.finish()
    normal = np.moveaxis(planes[3:], 0, -1)
    # The ray caster already follows the background rule (misses: P = N = 0, everything finite),
    # so finalize()'s clean-up passes over the arrays are skipped: they cost more than the kernel;
    # and check_gbuffer's too (tests/test_library_inputs.py checks that it would change nothing).
    return mark_checked(GBuffer(position=np.moveaxis(planes[:3], 0, -1), normal=normal,
                                 alpha=(normal != 0).any(-1).astype(np.float32), space="world", matid=matid,
                                 materials=layout.materials, source=f"procedural:{name}"))


def load_gbuffer(scene, *, size: tuple[int, int] | None = None, device=None) -> GBuffer:
    """The G-buffer a scene names, procedural or from its file."""
    spec = scene.gbuffer
    if spec.procedural is not None:
        w, h = size or (spec.width, spec.height)
        if size is not None and not image_size_ok(w, h):
            raise GBufferError(f"size: expected (width, height), {IMAGE_SIZE_RULE}, got {size!r}")
        return procedural(spec.procedural, int(w), int(h), scene.camera, spec.seed, device=device)
    gb = read_gbuffer(scene.resolve(spec.path), spec, scene.camera if getattr(scene, "has_camera", True) else None)
    if size is not None and tuple(size) != (gb.shape[1], gb.shape[0]):
        raise GBufferError(f"{gb.source}: --size applies only to procedural G-buffers (file is "
                           f"{gb.shape[1]}x{gb.shape[0]})")
    return gb
