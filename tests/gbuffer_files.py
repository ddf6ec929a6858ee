"""Helpers for tests: write small G-buffer files in a renderer's naming (single- and multi-part EXR)."""
from pathlib import Path

import numpy as np
import OpenImageIO as oiio


def _spec(w, h, names, types, part=None, window=None):
    spec = oiio.ImageSpec(w, h, len(names), "float")
    spec.channelnames = tuple(names)
    spec.channelformats = tuple(oiio.TypeDesc(t) for t in types)
    if part:
        spec.attribute("name", part)
    if window is not None:                                   # (x, y, full_w, full_h)
        spec.x, spec.y = window[0], window[1]
        spec.full_x, spec.full_y, spec.full_width, spec.full_height = 0, 0, window[2], window[3]
    return spec


def write_exr(path, channels: dict, *, types: dict | None = None, window=None, attributes: dict | None = None):
    """One part: channels name -> (H, W) array; types name -> 'half'/'float' (default float)."""
    names = list(channels)
    h, w = np.shape(channels[names[0]])
    types = [(types or {}).get(n, "float") for n in names]
    spec = _spec(w, h, names, types, window=window)
    for k, v in (attributes or {}).items():
        spec.attribute(k, v)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec), oiio.geterror()
    assert out.write_image(np.stack([np.asarray(channels[n], np.float32) for n in names], axis=-1))
    out.close()
    return Path(path)


def write_multipart(path, parts: list):
    """parts: [(part name, {channel: (H, W) array})]; every part may have its own size."""
    specs = []
    full = max(np.shape(next(iter(c.values())))[1] for _, c in parts), max(np.shape(next(iter(c.values())))[0] for _, c in parts)
    for name, chans in parts:
        h, w = np.shape(next(iter(chans.values())))
        specs.append(_spec(w, h, list(chans), ["float"] * len(chans), part=name, window=(0, 0) + full))
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), tuple(specs)), out.geterror()
    for k, (name, chans) in enumerate(parts):
        if k:
            assert out.open(str(path), specs[k], "AppendSubimage")
        assert out.write_image(np.stack([np.asarray(v, np.float32) for v in chans.values()], axis=-1))
    out.close()
    return Path(path)


def vector(prefix, arr, comps=("X", "Y", "Z")):
    return {f"{prefix}.{c}": arr[..., k] for k, c in enumerate(comps)}


def synthetic(h=6, w=8, seed=0):
    """Known passes: P in front of a camera at the origin (view space), unit N facing +z, kd, ks,
    material ids 1..3, alpha 0 on the first column (background: P = N = 0, depth 1e10)."""
    rng = np.random.default_rng(seed)
    P = np.stack([rng.uniform(-1, 1, (h, w)), rng.uniform(-1, 1, (h, w)), rng.uniform(-6, -3, (h, w))], -1)
    N = rng.normal(size=(h, w, 3))
    N[..., 2] = np.abs(N[..., 2]) + 1.0
    N /= np.linalg.norm(N, axis=-1, keepdims=True)
    kd = rng.uniform(0.1, 0.9, (h, w, 3))
    ks = rng.uniform(0.0, 0.5, (h, w, 3))
    matid = rng.integers(1, 4, (h, w)).astype(np.float32)
    alpha = np.ones((h, w), np.float32)
    depth = -P[..., 2]
    alpha[:, 0] = 0
    for a in (P, N, kd, ks):
        a[:, 0] = 0
    matid[:, 0] = 0
    depth[:, 0] = 1e10
    return {"P": P.astype(np.float32), "N": N.astype(np.float32), "kd": kd.astype(np.float32),
            "ks": ks.astype(np.float32), "matid": matid, "alpha": alpha, "depth": depth.astype(np.float32)}
