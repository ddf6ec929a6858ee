"""Image files: atomic writing, EXR channels and headers, reading.
(Display outputs with exposure and tone mapping are in compositing.py; the sRGB transfer function
and its constants in colour_reference.py.)

Every writer renders into a temporary file beside the target and renames it into place, so a
failed or interrupted run never leaves a half-written output and an existing file is replaced in one step.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from . import colour_reference


class OutputError(OSError):
    """An output cannot be written (the message names the path)."""


DISPLAY_FORMATS = {".png", ".jpg", ".jpeg", ".tif", ".tiff"}

# Input header attributes not carried to outputs: they describe the input file itself, or would
# make other programs misread ours (Blender reads BlenderMultiChannel files as its own layers; a
# texture's textureformat, wrap modes and maketx provenance would call a one-level scanline output a
# mip-mapped texture). The pixel aspect and screen window are set with the windows (carry_header).
_DROP = ("compression", "name", "type", "version", "chunkCount", "BlenderMultiChannel", "PixelAspectRatio",
         "screenWindowCenter", "screenWindowWidth", "textureformat", "wrapmodes", "wrapmode", "fovcot",
         "tiles")


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """sRGB transfer function (IEC 61966-2-1) of linear values clamped to [0, 1]: the display
    writers' clip, then colour_reference's encoding (the one source of its constants)."""
    return colour_reference.srgb_encode(np.clip(linear, 0.0, 1.0))


def carry_header(spec, source) -> None:
    """Give the output ImageSpec `spec` what an output keeps of its input's header `source` (an
    ImageSpec): metadata (less _DROP and reader-private oiio:/openexr: attributes), the data and
    display windows, the pixel aspect and the screen window that goes with the display window."""
    for attr in source.extra_attribs:
        if attr.name in _DROP or attr.name.startswith(("oiio:", "openexr:")):
            continue
        spec.attribute(attr.name, attr.type, attr.value)
    spec.x, spec.y = source.x, source.y
    spec.full_x, spec.full_y, spec.full_width, spec.full_height = (source.full_x, source.full_y,
                                                                   source.full_width, source.full_height)
    spec.attribute("PixelAspectRatio", float(source.get_float_attribute("PixelAspectRatio", 1.0)))
    for attr in source.extra_attribs:
        if attr.name in ("screenWindowCenter", "screenWindowWidth"):
            spec.attribute(attr.name, attr.type, attr.value)


def image_window(source) -> tuple | None:
    """(x, y, full_x, full_y, full_width, full_height) of an ImageSpec or a layouts.ImageFile: its
    data window's origin and its display window; None for None."""
    if source is None:
        return None
    if hasattr(source, "display_window"):              # layouts.ImageFile
        return tuple(source.data_window[:2]) + tuple(source.display_window)
    return (source.x, source.y, source.full_x, source.full_y, source.full_width, source.full_height)


def in_display_window(pixels: np.ndarray, window, fill=None) -> np.ndarray:
    """An (H, W, C) data window's pixels placed in their display window (image_window), for formats
    that keep no windows (PNG, JPEG, TIFF): the frame a compositor expects, overscan cropped and a
    crop's surround `fill` (C values: what a background pixel holds, the background colour at alpha
    0; default 0). The pixels themselves where the two windows agree (an output of an overscan
    G-buffer had been the data window, the frame lost)."""
    if window is None:
        return pixels
    x, y, fx, fy, fw, fh = (int(v) for v in window)
    h, w = pixels.shape[:2]
    if (x, y, w, h) == (fx, fy, fw, fh) or fw <= 0 or fh <= 0:
        return pixels
    out = np.zeros((fh, fw) + pixels.shape[2:], pixels.dtype)
    if fill is not None:
        out[...] = np.asarray(fill, pixels.dtype)
    x0, y0, x1, y1 = max(x, fx), max(y, fy), min(x + w, fx + fw), min(y + h, fy + fh)
    if x1 > x0 and y1 > y0:
        out[y0 - fy:y1 - fy, x0 - fx:x1 - fx] = pixels[y0 - y:y1 - y, x0 - x:x1 - x]
    return out


def output_folder(path) -> Path:
    """The folder an output file goes in, checked before any work: it must exist and be a folder,
    and `path` must not be one (it had been found only by the rename after all the work, and an
    extensionless folder had been called an unknown format)."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{path}: cannot write: is a folder (expected a file name in it)")
    directory = path.parent if str(path.parent) else Path(".")
    if directory.exists() and not directory.is_dir():
        raise OutputError(f"{path}: cannot write: {directory} is a file, not a folder")
    if not directory.is_dir():
        raise OutputError(f"{path}: cannot write: folder {directory} does not exist")
    return directory


def atomic_write(path, write) -> None:
    """Call write(tmp) on a temporary file beside `path`, then rename it into place with the usual
    file mode; on any failure, Ctrl-C or SIGTERM included (the CLI turns SIGTERM into SystemExit),
    the temporary file is removed and `path` is left as it was."""
    path = Path(path)
    directory = output_folder(path)
    tmp = None
    try:
        # the stem cut to 100 bytes: mkstemp adds ~10, and a name the file system takes as the output
        # (up to 255 bytes) had been too long as the temporary one
        stem = os.fsencode(path.stem)[:100].decode(errors="ignore") if os.name == "posix" else path.stem[:100]
        fd, tmp = tempfile.mkstemp(prefix=f".{stem}.", suffix=path.suffix, dir=directory)
        os.close(fd)
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)                # mkstemp makes 0600; give the output the usual mode
        os.replace(tmp, path)
        tmp = None                                   # renamed: nothing left to remove
    except OutputError:
        raise
    except OSError as exc:
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    finally:                                         # every exit, BaseException included
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


# PNG rows filtered with libpng's Sub filter only (PNG_FILTER_SUB) instead of its adaptive choice
# among all five per row: on this project's renders (docs/images, a 1080p shaded frame) it encoded
# 1.3-1.6x faster into files 3-13% smaller (one 10 kB image: 11 kB), since shaded surfaces vary
# smoothly along a row.
PNG_FILTER_SUB = 16


def refuse_overwrite(output, inputs) -> None:
    """OutputError where `output` is one of `inputs` (paths; None and non-file sources like
    "<memory>" or "procedural:spheres" are skipped): an input file is never overwritten."""
    out = Path(output).resolve()
    for src in inputs:
        if src is not None and out == Path(src).resolve():
            raise OutputError(f"{output}: refusing to overwrite an input file")


def input_files(scene=None, gbuffer=None) -> list:
    """The files a shaded result was made from: the scene file and the G-buffer file, where there are."""
    files = [getattr(scene, "source", None)]
    source = getattr(gbuffer, "source", None)
    if source and Path(str(source)).is_file():
        files.append(source)
    return files


def write_image_spec(path, spec, pixels, *, band_rows: int = 0) -> None:
    """Write `pixels` with an OpenImageIO ImageSpec through a temporary file (see atomic_write).
    PNG files get PNG_FILTER_SUB unless the spec names a filter. `pixels`: an (H, W, C) array, or a
    function rows(r0, r1) giving those rows of it, called for bands of band_rows rows in order."""
    import OpenImageIO as oiio

    if Path(path).suffix.lower() == ".png" and spec.getattribute("png:filter") is None:
        spec.attribute("png:filter", PNG_FILTER_SUB)

    def write(tmp):
        out = oiio.ImageOutput.create(tmp)
        if out is None or not out.open(tmp, spec):
            raise OutputError(f"{path}: cannot write: "
                              f"{last_error_line(oiio.geterror() or (out.geterror() if out else ''))}")
        try:
            if callable(pixels):
                ok = True
                for r0 in range(0, spec.height, band_rows):
                    r1 = min(spec.height, r0 + band_rows)
                    ok = out.write_scanlines(spec.y + r0, spec.y + r1, spec.z, pixels(r0, r1))
                    if not ok:
                        break
            else:
                ok = out.write_image(pixels)
        finally:                                     # closed before atomic_write removes the file
            out.close()
        if not ok:
            raise OutputError(f"{path}: cannot write: {last_error_line(out.geterror())}")

    atomic_write(path, write)


def write_channels(path, pixels: np.ndarray, names: list[str], *, attributes: dict | None = None,
                   pixel_type: str = "float", compression: str = "zip", source=None) -> None:
    """Write an (H, W, C) array with the given channel names (EXR keeps them as is). `source`: an
    input's ImageSpec whose windows, pixel aspect and metadata the file keeps (carry_header)."""
    import OpenImageIO as oiio

    pixels = np.ascontiguousarray(pixels, dtype=np.float32)
    h, w, c = pixels.shape
    if len(names) != c:
        raise ValueError(f"{len(names)} channel names for {c} channels")

    spec = oiio.ImageSpec(w, h, c, pixel_type)
    if source is not None:
        carry_header(spec, source)
    spec.channelnames = tuple(names)
    if "A" in names:
        spec.alpha_channel = names.index("A")
    spec.attribute("compression", compression)
    for key, value in (attributes or {}).items():
        spec.attribute(key, value)
    write_image_spec(path, spec, pixels)


JPEG_MAX_SIDE = 65500          # libjpeg's limit on either side
PNG_MAX_SIDE = 1_000_000       # libpng's default user limit on either side (PNG_USER_WIDTH_MAX)


def check_output_size(path, width: int, height: int) -> None:
    """OutputError before any work where the format cannot hold an image of this size (JPEG; PNG as
    libpng writes it: it had failed only after shading, with libpng's own lines)."""
    suffix = Path(path).suffix.lower()
    if suffix in (".jpg", ".jpeg") and max(width, height) > JPEG_MAX_SIDE:
        raise OutputError(f"{path}: a JPEG holds at most {JPEG_MAX_SIDE} pixels a side, the image is "
                          f"{width}x{height}: write PNG, TIFF or EXR")
    if suffix == ".png" and max(width, height) > PNG_MAX_SIDE:
        raise OutputError(f"{path}: libpng writes at most {PNG_MAX_SIDE} pixels a side, the image is "
                          f"{width}x{height}: write TIFF or EXR")


def last_error_line(text: str, default: str = "unknown error") -> str:
    """The last line of an OpenImageIO error text (one message, not a dump of every complaint; at
    most 300 characters), or `default` where it has none."""
    lines = [line for line in (text or "").strip().splitlines() if line.strip()]
    return lines[-1][:300] if lines else default


#: part names of a multi-part file's beauty image (Arnold and Nuke write "rgba")
BEAUTY_PART_NAMES = ("rgba", "beauty", "c", "default", "main")


def _image_part(inp, path) -> int:
    """The part (subimage) of an open file that is its image, left current: of a multi-part EXR,
    the beauty-named part ("rgba"), else OutputError listing the parts (part 0, whatever it held,
    had been read: a file's normals converted as colour); of any other file its first subimage (a
    multi-page TIFF's first page). A deep image is refused (read flat, its samples came out as
    garbage)."""
    names = []
    while inp.seek_subimage(len(names), 0):
        names.append(inp.spec().getattribute("name") or "")
    beauty = [k for k, name in enumerate(names) if name.lower() in ("",) + BEAUTY_PART_NAMES]
    if inp.format_name() != "openexr":
        beauty = [0]
    if len(names) > 1 and len(beauty) != 1:
        listing = ", ".join(repr(n) if n else f"part {k} (unnamed)" for k, n in enumerate(names))
        raise OutputError(f"{path}: a multi-part file ({listing}): expected one beauty part (named "
                          f"{', '.join(BEAUTY_PART_NAMES[:2])} or unnamed) to read; extract the one wanted "
                          "first (oiiotool FILE --subimage NAME -o OUT.exr)")
    sub = beauty[0] if len(names) > 1 else 0
    inp.seek_subimage(sub, 0)
    if inp.spec().deep:
        raise OutputError(f"{path}: a deep image (samples per pixel): expected a flat image; flatten it first "
                          "(oiiotool FILE --flatten -o OUT.exr, or Nuke's DeepToImage)")
    return sub


#: an EXR's 32-bit integer channel types (UINT: Arnold's ID AOVs, custom material ids, an alpha):
#: values, not codes, read as the integers they hold by read_image and the G-buffer reader
#: (layouts.read_pass_arrays); OpenImageIO's float conversion divides them by 2^32 - 1 (3 -> 7e-10)
EXR_INTEGER_TYPES = ("uint", "int", "uint32", "int32")


def read_image(path, *, with_spec: bool = False):
    """An image file as float32 (H, W, C) plus its channel names (and its ImageSpec with_spec).
    Alpha is read unassociated: colour values come back as stored, not divided or multiplied. An
    EXR's integer (UINT) channels are their integers; an integer file's codes are in [0, 1]."""
    import OpenImageIO as oiio

    if Path(path).is_dir() or not Path(path).exists():    # not OpenImageIO's "truncated or corrupt?" below
        raise OutputError(f"{path}: {'is a folder' if Path(path).is_dir() else 'file not found'}: "
                          "expected an image file to read")
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), config)
    if inp is None:                  # OpenImageIO's last line only (a damaged header gives one per attribute)
        raise OutputError(f"{path}: cannot read as an image (truncated or corrupt?): {last_error_line(oiio.geterror())}")
    try:
        sub = _image_part(inp, path)
        spec = inp.spec()
        data = inp.read_image(sub, 0, 0, spec.nchannels, "float")
        error = inp.geterror() if data is None else ""
        if data is not None and inp.format_name() == "openexr":
            data = np.array(data, np.float32).reshape(spec.height, spec.width, spec.nchannels)
            for k, stored in enumerate(spec.channelformats or (spec.format,) * spec.nchannels):
                if str(stored) in EXR_INTEGER_TYPES:     # its integers, as the G-buffer reader takes them
                    ints = inp.read_image(sub, 0, k, k + 1, str(stored))
                    if ints is None:
                        data, error = None, inp.geterror()
                        break
                    data[..., k] = np.asarray(ints).reshape(spec.height, spec.width)
    finally:
        inp.close()
    if data is None:
        raise OutputError(f"{path}: cannot read pixels (truncated or corrupt?): {last_error_line(error)}")
    pixels = np.asarray(data, np.float32).reshape(spec.height, spec.width, spec.nchannels)
    return (pixels, list(spec.channelnames), spec) if with_spec else (pixels, list(spec.channelnames))
