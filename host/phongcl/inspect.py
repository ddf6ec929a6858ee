"""`phongcl inspect FILE`: what phongcl finds in a G-buffer file, before shading it.

Reports the layout (phongcl.layouts), each pass with its channels, stored type and value range,
the background rule in force, coverage (hit / background / fractional-alpha pixels), the range of
normal lengths on surface pixels, NaN counts, material ids, and (with a scene's camera) how many
normals face away from the eye. Given a scene (.toml), its [gbuffer] settings and camera are used.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .gbuffer import DEPTH_SENTINEL, GBufferError, load_passes
from .layouts import read_passes
from .scene import Camera, GBufferSpec


def _range(values: np.ndarray) -> str:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return "no finite values"
    return f"{finite.min():.6g} .. {finite.max():.6g}"


def inspect_file(path: str | Path, spec: GBufferSpec | None = None, camera: Camera | None = None) -> str:
    """The report as text (raises GBufferError like read_gbuffer on a bad file)."""
    path = Path(path)
    if path.is_dir():
        raise GBufferError(f"{path}: is a folder: expected a G-buffer file (.exr or .npz) or a scene (.toml)")
    if not path.is_file():
        raise GBufferError(f"{path}: G-buffer file not found")
    spec = spec or GBufferSpec(path=str(path))
    if spec.layer is not None and path.suffix.lower() == ".npz":     # an .npz has no layers to choose from
        raise GBufferError(f"{path}: --layer {spec.layer}: an .npz G-buffer has no layers")
    passes, info = read_passes(path, spec)
    layout, image = info["layout"], info["image"]
    lines = [f"file: {path}"]
    if image is not None:
        x, y, w, h = image.data_window
        fx, fy, fw, fh = image.display_window
        lines.append(f"format: {image.format_name}, {w}x{h}, {len(image.stored_channels())} channels, "
                     f"{len(image.parts)} part(s){' (' + ', '.join(p or '-' for p in image.parts) + ')' if len(image.parts) > 1 else ''}")
        lines.append(f"data window: {w}x{h} at ({x}, {y}); display window: {fw}x{fh} at ({fx}, {fy}); "
                     f"pixel aspect {image.pixel_aspect:g}")
    lines.append(f"layout: {layout.describe()}")
    lines.append("passes:")
    for what, arr in passes.items():
        names = layout.passes.get(what, (what,))
        types = "/".join(sorted(set(info["types"].get(what, ("?",)))))
        lines.append(f"  {what:9s} {', '.join(names)}  [{types}]  range {_range(np.asarray(arr, np.float64))}")
    if image is not None:
        used = {image.channels[n] for names in layout.passes.values() for n in names if n in image.channels}
        unused = [n for n in image.stored_channels() if image.channels[n] not in used]   # by where stored
        if unused:
            lines.append(f"  (not used: {', '.join(unused[:24])}{' ...' if len(unused) > 24 else ''})")

    rules = []
    if "alpha" in passes:
        rules.append(f"alpha == 0 ({layout.passes['alpha'][0]})")
    if "depth" in passes and spec.depth == "inverse":                # 1/z: no hit where 1/z <= 0
        rules.append(f"1/depth <= {1 / DEPTH_SENTINEL:g} or infinite ({layout.passes['depth'][0]}, gbuffer.depth = inverse)")
    elif "depth" in passes:
        at_eye = ", <= 0" if "position" not in passes else ""     # only where P is rebuilt from the depth
        rules.append(f"depth >= {DEPTH_SENTINEL:g}{at_eye} or infinite ({layout.passes['depth'][0]})")
    rules += ["N == 0", "NaN/inf in any pass"]
    lines.append("background rule: a pixel is background where " + ", or ".join(rules))

    if "normal" not in passes:
        raise GBufferError(f"{path}: no normal pass in the G-buffer: expected N.X/Y/Z (or <ViewLayer>.Normal.X/Y/Z, "
                           "or gbuffer.channels.normal)")
    notes = []
    cam = camera
    if cam is None:
        cam = Camera()
        if "position" not in passes:
            notes.append("no camera given: P rebuilt from depth with a default camera (coverage only)")
    gb = load_passes(passes, spec, cam, path, window=None if image is None else image.data_window[:2] + image.display_window,
                     meta=info)
    total = gb.alpha.size
    hit = int((gb.alpha >= 1).sum())
    frac = int(((gb.alpha > 0) & (gb.alpha < 1)).sum())
    lines.append(f"coverage: {total} pixels: {hit} hit (alpha 1), {total - hit - frac} background, {frac} fractional")
    raw_n = np.asarray(passes["normal"], np.float64)
    length = np.linalg.norm(np.nan_to_num(raw_n), axis=-1)[gb.hit]
    if length.size:
        lines.append(f"normal length on surface pixels: {length.min():.5f} .. {length.max():.5f} (renormalised to 1)")
    if frac:
        lines.append(f"fractional-alpha pixels: colours un-premultiplied by alpha; {gb.meta['edge_filled']} took P "
                     "from a neighbour (their single-sample P/depth missed)")
    if gb.nan_pixels:
        per = ", ".join(f"{k} {v}" for k, v in gb.meta["nan_by_pass"].items())
        lines.append(f"NaN/inf: {gb.nan_pixels} pixel(s) ({per}); shaded as background (--strict: an error)")
    else:
        lines.append("NaN/inf: none")
    if "matid" in passes:
        ids = np.asarray(passes["matid"], np.float64)[gb.hit]
        values, counts = np.unique(ids[np.isfinite(ids)], return_counts=True)
        nonint = int((np.abs(ids - np.rint(ids)) > 1e-4).sum())
        shown = ", ".join(f"{v:g}: {c}" for v, c in zip(values[:16], counts[:16])) + (" ..." if len(values) > 16 else "")
        lines.append(f"material ids on surface pixels: {shown}" + (f"; {nonint} not whole (rounded)" if nonint else ""))
    if camera is not None:
        lines.append(f"normals facing away from the eye (N.V < 0): {gb.meta['faced_viewer']} (bent to N.V = 0, "
                     "or flipped where N.V < -0.25)")
    lines += [f"note: {n}" for n in notes]
    return "\n".join(lines)
