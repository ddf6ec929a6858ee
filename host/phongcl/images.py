"""Image files: atomic writing, EXR channels, reading; the sRGB transfer function.
(Display outputs with exposure and tone mapping are in compositing.py.)

Every writer renders into a temporary file beside the target and renames it into place, so a
failed run never leaves a half-written output and an existing file is replaced in one step.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np


class OutputError(OSError):
    """An output cannot be written (the message names the path)."""


DISPLAY_FORMATS = {".png", ".jpg", ".jpeg", ".tif", ".tiff"}


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """sRGB transfer function (IEC 61966-2-1) of linear values clamped to [0, 1]."""
    x = np.clip(linear, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def atomic_write(path, write) -> None:
    """Call write(tmp) on a temporary file beside `path`, then rename it into place with the usual
    file mode; on any failure the temporary file is removed and `path` is left as it was."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise OutputError(f"{path}: cannot write: folder {directory} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=directory)
        os.close(fd)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)                # mkstemp makes 0600; give the output the usual mode
        os.replace(tmp, path)
    except OSError as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OutputError):
            raise
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


# PNG rows filtered with libpng's Sub filter only (PNG_FILTER_SUB) instead of its adaptive choice
# among all five per row: on this project's renders (docs/images, a 1080p shaded frame) it encoded
# 1.3-1.6x faster into files 3-13% smaller (one 10 kB image: 11 kB), since shaded surfaces vary
# smoothly along a row.
PNG_FILTER_SUB = 16


def write_image_spec(path, spec, pixels: np.ndarray) -> None:
    """Write `pixels` with an OpenImageIO ImageSpec through a temporary file (see atomic_write).
    PNG files get PNG_FILTER_SUB unless the spec names a filter."""
    import OpenImageIO as oiio

    if Path(path).suffix.lower() == ".png" and spec.getattribute("png:filter") is None:
        spec.attribute("png:filter", PNG_FILTER_SUB)

    def write(tmp):
        out = oiio.ImageOutput.create(tmp)
        if out is None or not out.open(tmp, spec):
            raise OutputError(f"{path}: cannot write: {oiio.geterror() or (out.geterror() if out else '')}")
        ok = out.write_image(pixels)
        out.close()
        if not ok:
            raise OutputError(f"{path}: cannot write: {out.geterror()}")

    atomic_write(path, write)


def write_channels(path, pixels: np.ndarray, names: list[str], *, attributes: dict | None = None,
                   pixel_type: str = "float", compression: str = "zip") -> None:
    """Write an (H, W, C) array with the given channel names (EXR keeps them as is)."""
    import OpenImageIO as oiio

    pixels = np.ascontiguousarray(pixels, dtype=np.float32)
    h, w, c = pixels.shape
    if len(names) != c:
        raise ValueError(f"{len(names)} channel names for {c} channels")

    spec = oiio.ImageSpec(w, h, c, pixel_type)
    spec.channelnames = tuple(names)
    if "A" in names:
        spec.alpha_channel = names.index("A")
    spec.attribute("compression", compression)
    for key, value in (attributes or {}).items():
        spec.attribute(key, value)
    write_image_spec(path, spec, pixels)


def read_image(path, *, with_spec: bool = False):
    """An image file as float32 (H, W, C) plus its channel names (and its ImageSpec with_spec).
    Alpha is read unassociated: colour values come back as stored, not divided or multiplied."""
    import OpenImageIO as oiio

    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), config)
    if inp is None:
        raise OutputError(f"{path}: cannot read: {oiio.geterror()}")
    spec = inp.spec()
    data = inp.read_image(0, 0, 0, spec.nchannels, "float")
    inp.close()
    if data is None:
        raise OutputError(f"{path}: cannot read pixels")
    pixels = np.asarray(data, np.float32).reshape(spec.height, spec.width, spec.nchannels)
    return (pixels, list(spec.channelnames), spec) if with_spec else (pixels, list(spec.channelnames))
