"""Writing images: EXR (linear float) and display formats (sRGB-encoded PNG etc.), atomically.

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


def _atomic(path: Path, write) -> None:
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise OutputError(f"{path}: cannot write: folder {directory} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=directory)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_channels(path, pixels: np.ndarray, names: list[str], *, attributes: dict | None = None,
                   pixel_type: str = "float", compression: str = "zip") -> None:
    """Write an (H, W, C) array with the given channel names (EXR keeps them as is)."""
    import OpenImageIO as oiio

    pixels = np.ascontiguousarray(pixels, dtype=np.float32)
    h, w, c = pixels.shape
    if len(names) != c:
        raise ValueError(f"{len(names)} channel names for {c} channels")

    def write(tmp):
        spec = oiio.ImageSpec(w, h, c, pixel_type)
        spec.channelnames = tuple(names)
        if "A" in names:
            spec.alpha_channel = names.index("A")
        spec.attribute("compression", compression)
        for key, value in (attributes or {}).items():
            spec.attribute(key, value)
        out = oiio.ImageOutput.create(tmp)
        if out is None or not out.open(tmp, spec):
            raise OutputError(f"{path}: cannot write: {oiio.geterror() or (out.geterror() if out else '')}")
        ok = out.write_image(pixels)
        out.close()
        if not ok:
            raise OutputError(f"{path}: cannot write: {out.geterror()}")

    _atomic(Path(path), write)


def write_display(path, rgba: np.ndarray, *, bits: int = 8, attributes: dict | None = None) -> None:
    """Write linear RGBA as an sRGB-encoded 8- or 16-bit image (PNG, JPEG, TIFF); alpha stays linear."""
    import OpenImageIO as oiio

    path = Path(path)
    rgba = np.asarray(rgba, dtype=np.float32)
    encoded = np.concatenate([srgb_encode(rgba[..., :3]), np.clip(rgba[..., 3:4], 0.0, 1.0)], axis=-1)
    if path.suffix.lower() in (".jpg", ".jpeg"):
        encoded = encoded[..., :3]            # JPEG has no alpha
    scale = 255.0 if bits == 8 else 65535.0
    data = np.rint(encoded * scale).astype(np.uint8 if bits == 8 else np.uint16)
    h, w, c = data.shape

    def write(tmp):
        spec = oiio.ImageSpec(w, h, c, "uint8" if bits == 8 else "uint16")
        spec.channelnames = ("R", "G", "B", "A")[:c]
        if c == 4:
            spec.alpha_channel = 3
        spec.attribute("oiio:ColorSpace", "sRGB")
        for key, value in (attributes or {}).items():
            spec.attribute(key, value)
        out = oiio.ImageOutput.create(tmp)
        if out is None or not out.open(tmp, spec):
            raise OutputError(f"{path}: cannot write: {oiio.geterror()}")
        ok = out.write_image(data)
        out.close()
        if not ok:
            raise OutputError(f"{path}: cannot write: {out.geterror()}")

    _atomic(path, write)


def write_image(path, rgba: np.ndarray, *, attributes: dict | None = None) -> None:
    """EXR: float RGBA, linear. PNG/JPEG/TIFF: 8-bit sRGB of the clamped result."""
    suffix = Path(path).suffix.lower()
    if suffix == ".exr":
        write_channels(path, rgba, ["R", "G", "B", "A"], attributes=attributes)
    elif suffix in DISPLAY_FORMATS:
        write_display(path, rgba, attributes=attributes)
    else:
        raise OutputError(f"{path}: unknown output format {suffix or '(none)'}: expected .exr, .png, .jpg or .tif")


def read_image(path) -> tuple[np.ndarray, list[str]]:
    """An image file as float32 (H, W, C) plus its channel names."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise OutputError(f"{path}: cannot read: {oiio.geterror()}")
    spec = inp.spec()
    data = inp.read_image(0, 0, 0, spec.nchannels, "float")
    inp.close()
    if data is None:
        raise OutputError(f"{path}: cannot read pixels")
    return np.asarray(data, np.float32).reshape(spec.height, spec.width, spec.nchannels), list(spec.channelnames)
