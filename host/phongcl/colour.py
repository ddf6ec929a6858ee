"""Colour spaces and perceptual encodings on an OpenCL device (kernels/colour.cl).

    out = phongcl.colour.convert(image, "rgb", "hsv")             # (..., 3|4) float32, on the device
    ref = phongcl.colour.reference.convert(image, "rgb", "hsv")   # the same in NumPy (float64)

Every conversion goes through linear RGB, in one kernel launch specialised for the pair:
out = encode_dst(2**exposure * decode_src(in)); a last extra channel (alpha) is copied untouched.
The spaces, their equations and constants are those of phongcl.colour_reference (see its docstring);
this module only turns them into build options and runs the kernel. `Converter` runs on existing
device buffers (interleaved float32 pixels), so a pipeline stage or a benchmark does no host copies.
"""
from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import pyopencl as cl

from . import colour_reference as reference
from . import structs
from .colour_reference import (CHANNELS, DEFAULT_GAMMA, DEFAULT_LOG_STOPS, SPACES, ColourError, check_options,
                               check_space)
from .compositing import OUTPUT_DEFAULTS, check_compression, file_background, unpremultiply
from .images import check_output_size, image_window, read_image
from .runtime import Runtime, get_runtime, output_array

__all__ = ["CHANNELS", "MAX_EXPOSURE_STOPS", "SPACES", "ColourError", "Converter", "check_exposure", "convert",
           "convert_buffer", "convert_file", "out_channels", "output_defines", "read_space_image", "reference",
           "write_space_image"]

# Which kernel branch decodes / encodes each space (colour.cl: DECODE_<X>, ENCODE_<X>).
_DECODE = {"rgb": "RGB", "cmy": "CMY", "hsv": "HSV", "yiq": "YIQ", "y": "GREY", "y709": "GREY",
           "srgb": "SRGB", "gamma": "GAMMA", "log": "LOG"}
_ENCODE = {"rgb": "RGB", "cmy": "CMY", "hsv": "HSV", "yiq": "YIQ", "y": "LUMA", "y709": "LUMA",
           "srgb": "SRGB", "gamma": "GAMMA", "log": "LOG"}


#: 16-pixel packs per work-item of the fast kernel (colour_fast.cl's PACKS_PER_ITEM): on PoCL 4 ran
#: ~15% faster than 1 at 1080p RGB->HSV (2 to 8 alike; bench/RESULTS.md, "Colour conversion speed").
FAST_PACKS_PER_ITEM = 4
#: colour_fast.cl's software prefetch distance in pixels (COLOUR_PREFETCH; 512 measured best of 512
#: and 2048 on images in DRAM, and neutral on cache-resident ones).
FAST_PREFETCH_PIXELS = 512

#: kernel kind -> (source, kernel name, build options, pixels per work-item). "fast" (colour_fast.cl,
#: 16-pixel packs in float16 vectors, FAST_PACKS_PER_ITEM per work-item, no built-in calls; errors in
#: kernels/colour_fast.h) is the default; "simple" (colour.cl, one pixel per work-item) is the readable
#: kernel, tested alike.
#: -cl-denorms-are-zero: denormal inputs (|x| < 1.2e-38) count as 0, as in the fast shading kernel.
KERNELS = {"fast": ("colour_fast.cl", "convert_fast",
                    (*structs.FAST_BUILD_OPTIONS, f"-DPACKS_PER_ITEM={FAST_PACKS_PER_ITEM}",
                     f"-DCOLOUR_PREFETCH={FAST_PREFETCH_PIXELS}"),
                    structs.FAST_PACK * FAST_PACKS_PER_ITEM),
           "simple": ("colour.cl", "convert", (), 1)}
WORK_GROUP = 256    # work-items per group; measured best of 8..256 on PoCL (64 to 1024 alike with 4 packs)

#: the largest |exposure| in stops: 2^64 (1.8e19) is far past any use, and its scale factor and
#: reciprocal stay normal float32 numbers (2.0 ** 1e6 raised OverflowError, nan/inf gave flat images)
MAX_EXPOSURE_STOPS = 64.0


def check_exposure(stops) -> float:
    """`stops` as a float if it is finite and within +-MAX_EXPOSURE_STOPS, else ColourError."""
    try:
        value = float(stops)
    except (TypeError, ValueError):
        raise ColourError(f"exposure: expected a number of stops, got {stops!r}") from None
    if not (abs(value) <= MAX_EXPOSURE_STOPS):        # false for nan too
        raise ColourError(f"exposure: expected a finite number of stops from {-MAX_EXPOSURE_STOPS:g} to "
                          f"{MAX_EXPOSURE_STOPS:g}, got {stops!r}")
    return value


def _float(value: float) -> str:
    """A float32 literal that rounds to the same float32 as `value`."""
    return np.format_float_scientific(np.float32(value), unique=True) + "f"


def _float3(row) -> str:
    return "(float3)(" + ",".join(_float(v) for v in row) + ")"


def kernel_defines(src: str, dst: str, alpha: bool) -> dict:
    """The -D options of colour.cl for one pair of spaces, constants taken from the reference."""
    return dict(_kernel_defines(src, dst, bool(alpha)))


@functools.lru_cache(maxsize=None)
def _kernel_defines(src: str, dst: str, alpha: bool) -> tuple:
    """kernel_defines' items, made once per pair (formatting the ~30 literals took ~0.12 ms a call)."""
    luma = reference.LUMA_709 if dst == "y709" else reference.LUMA_601
    defines = {f"DECODE_{_DECODE[src]}": None, f"ENCODE_{_ENCODE[dst]}": None,
               "IN_CH": len(CHANNELS[src]) + alpha, "OUT_CH": len(CHANNELS[dst]) + alpha,
               "LUMA": _float3(luma),
               "SRGB_LINEAR_BREAK": _float(reference.SRGB_LINEAR_BREAK),
               "SRGB_ENCODED_BREAK": _float(reference.SRGB_ENCODED_BREAK),
               "SRGB_SLOPE": _float(reference.SRGB_SLOPE), "SRGB_OFFSET": _float(reference.SRGB_OFFSET),
               "SRGB_EXPONENT": _float(reference.SRGB_EXPONENT), "LOG_MID_GREY": _float(reference.LOG_MID_GREY)}
    for k in range(3):
        defines[f"YIQ_R{k}"] = _float3(reference.YIQ_FROM_RGB[k])
        defines[f"RGB_Q{k}"] = _float3(reference.RGB_FROM_YIQ[k])
    return tuple(defines.items())


def output_defines(space: str, *, exposure: float = 0.0, gamma: float = DEFAULT_GAMMA,
                   log_stops=DEFAULT_LOG_STOPS) -> tuple[dict, int]:
    """-D options that make a shading kernel convert its linear RGBA result to `space` at its final
    store (kernels/colour_output.h), and the floats per output pixel (alpha included). Same
    constants, options and result as Converter("rgb", space, alpha=True) run after it."""
    space = check_space(space)
    output_constants(exposure=exposure, gamma=gamma, log_stops=log_stops)      # the options' checks
    defines = {**kernel_defines("rgb", space, True), "OUTPUT_SPACE": space.upper()}
    return defines, out_channels(space, True)


def output_constants(*, exposure: float = 0.0, gamma: float = DEFAULT_GAMMA,
                     log_stops=DEFAULT_LOG_STOPS) -> tuple[tuple, tuple]:
    """The run-time constants of a shading kernel's output space (its params' output_encode and
    output_toe, kernels/colour_output.h): (2^exposure, 1/gamma, log MIN, 1/(MAX - MIN)) and (the
    log code's toe x0, its slope). Run-time values, so that a new exposure needs no new program."""
    gamma, low, high = check_options(gamma, log_stops)
    x0, slope = reference.log_toe((low, high))
    return (2.0 ** check_exposure(exposure), 1.0 / gamma, low, 1.0 / (high - low)), (x0, slope, 0.0, 0.0)


def out_channels(space: str, alpha: bool) -> int:
    """Floats per pixel of an image in `space` (with alpha: one more)."""
    return len(CHANNELS[check_space(space)]) + bool(alpha)


class Converter:
    """The conversion kernel for one pair of spaces, built once, runnable on device buffers.

        conv = Converter("rgb", "yiq", alpha=True, device=rt)
        event = conv(src_buf, dst_buf, n_pixels)     # src: n*in_channels floats, dst: n*out_channels

    `src_buf` and `dst_buf` hold interleaved float32 pixels (RGBA, RGB, Y, YA ... as in_channels and
    out_channels say); they must be different buffers. The call enqueues and returns the event.
    """

    def __init__(self, src: str, dst: str, *, alpha: bool = False, device=None, exposure: float = 0.0,
                 gamma: float = DEFAULT_GAMMA, log_stops=DEFAULT_LOG_STOPS, kernel: str = "fast"):
        self.src, self.dst, self.alpha = check_space(src), check_space(dst), bool(alpha)
        if kernel not in KERNELS:
            raise ColourError(f"unknown colour kernel {kernel!r}: expected one of {', '.join(KERNELS)}")
        self.kernel_kind = kernel
        gamma, low, high = check_options(gamma, log_stops)
        self.runtime: Runtime = get_runtime(device)
        self.in_channels = len(CHANNELS[self.src]) + self.alpha
        self.out_channels = len(CHANNELS[self.dst]) + self.alpha
        source, name, options, self.pixels_per_item = KERNELS[kernel]
        # The program now; its kernel object at each call, from the runtime's per-thread cache (one
        # made anew cost ~1 ms a conversion; one shared by threads would mix their arguments).
        self.program, self._program_key = self.runtime.program_and_key(
            source, kernel_defines(self.src, self.dst, self.alpha), options)
        self._kernel_name = name
        x0, slope = reference.log_toe((low, high))
        span = high - low
        self.scalars = (2.0 ** check_exposure(exposure), gamma, 1.0 / gamma, low, span, 1.0 / span, x0, slope,
                        1.0 / slope)

    def __call__(self, src_buf: cl.Buffer, dst_buf: cl.Buffer, n_pixels: int, wait_for=None) -> cl.Event:
        self.runtime.check_process()
        queue = self.runtime.queue
        if n_pixels <= 0:
            return cl.enqueue_marker(queue, wait_for=wait_for)
        need_in, need_out = self.nbytes(int(n_pixels))
        if src_buf.size < need_in or dst_buf.size < need_out:    # the kernel would read or write past them
            raise ValueError(f"Converter: {n_pixels} pixels need {need_in} bytes in and {need_out} out; the "
                             f"buffers hold {src_buf.size} and {dst_buf.size}")
        if src_buf.int_ptr == dst_buf.int_ptr:
            raise ValueError("Converter: src_buf and dst_buf must be different buffers (pixels would be "
                             "overwritten while other work-items read them)")
        items = -(-int(n_pixels) // self.pixels_per_item)
        global_size = (-(-items // WORK_GROUP) * WORK_GROUP,)    # whole work-groups; the kernel checks n
        kernel = self.runtime.thread_kernel(self.program, self._program_key, self._kernel_name, SCALAR_DTYPES)
        return kernel(queue, global_size, (WORK_GROUP,), src_buf, dst_buf, int(n_pixels), *self.scalars,
                      wait_for=wait_for)

    def nbytes(self, n_pixels: int) -> tuple[int, int]:
        """Bytes read and written for n_pixels (what a bandwidth figure divides by time)."""
        return 4 * self.in_channels * n_pixels, 4 * self.out_channels * n_pixels


SCALAR_DTYPES = [None, None, np.int32] + [np.float32] * 9   # the colour kernels' arguments


@functools.lru_cache(maxsize=64)
def _converter(src: str, dst: str, alpha: bool, runtime: Runtime, exposure: float, gamma: float, log_stops: tuple,
               kernel: str) -> Converter:
    """convert's Converter for these settings, made once (its checks and program lookup took ~0.1 ms
    of every call; a Converter is reusable, from any thread, as its own tests show)."""
    return Converter(src, dst, alpha=alpha, device=runtime, exposure=exposure, gamma=gamma, log_stops=log_stops,
                     kernel=kernel)


def convert_buffer(src_buf: cl.Buffer, dst_buf: cl.Buffer, n_pixels: int, src: str, dst: str, *,
                   alpha: bool = True, device=None, wait_for=None, **options) -> tuple[cl.Event, int]:
    """Convert n_pixels interleaved float32 pixels from src_buf into dst_buf on the device (no host
    copy). With alpha=True the input is RGBA-like (as shading.shade writes: n_pixels*4 floats).
    Returns the event and the floats per output pixel."""
    conv = Converter(src, dst, alpha=alpha, device=device, **options)
    return conv(src_buf, dst_buf, n_pixels, wait_for=wait_for), conv.out_channels


def convert(image, src: str, dst: str, *, device=None, exposure: float = 0.0, gamma: float = DEFAULT_GAMMA,
            log_stops=DEFAULT_LOG_STOPS, kernel: str = "fast", zero_copy: bool | None = None,
            out: np.ndarray | None = None) -> np.ndarray:
    """Convert an (..., C) float image from space `src` to `dst` on the device; returns float32
    (..., channels of dst [+ alpha]). C is the channel count of src, or one more for alpha.
    kernel: "fast" (colour_fast.cl) or "simple" (the readable colour.cl), see KERNELS.
    zero_copy: None = where the device shares host memory (Runtime.wrap: the kernel reads the image
    and writes the result array in place); False copies in and out of device buffers (tests).
    out: a writable C-contiguous float32 array of the result's shape to convert into (returned), as
    OpenCV's dst: for converting frame after frame (runtime.output_array)."""
    src, dst = check_space(src), check_space(dst)
    given = np.asarray(image)
    if given.dtype.kind in "biu":          # 8-bit codes would be taken as values up to 255 (255 srgb -> 5e5)
        raise ColourError(f"convert: the image holds {given.dtype} values: expected floats (an 8-bit image's "
                          "codes / 255; read_space_image reads a file so)")
    if given.dtype.kind != "f":            # complex: its imaginary part had been dropped with a warning
        raise ColourError(f"convert: the image holds {given.dtype} values: expected real floats")
    image = np.asarray(given, dtype=np.float32)
    colour, alpha = reference.split_alpha(image, src)          # validates the channel count
    conv = _converter(src, dst, alpha is not None, get_runtime(device), float(exposure), float(gamma),
                      tuple(float(v) for v in log_stops), kernel)
    rt = conv.runtime
    n = int(np.prod(image.shape[:-1], dtype=np.int64))
    out = output_array(out, image.shape[:-1] + (conv.out_channels,), {"the input image": image})
    if n == 0:
        return out
    pixels = np.ascontiguousarray(image.reshape(n, conv.in_channels))
    if rt.shares_host_memory if zero_copy is None else zero_copy:      # CPU devices: in place, no copies
        dst_buf = rt.wrap(out, writable=True)
        try:
            conv(rt.wrap(pixels), dst_buf, n)
            rt.sync(dst_buf, out)
        except BaseException:              # the kernel works in place: finish before the arrays go
            try:
                rt.queue.finish()
            except Exception:              # (a failing device): the exception that came is reported
                pass
            raise
        return out
    dst_buf = rt.empty(out.nbytes)
    conv(rt.buffer(pixels), dst_buf, n)
    cl.enqueue_copy(rt.queue, out, dst_buf)
    rt.queue.finish()
    return out


# --- files ------------------------------------------------------------------------------------------

FLOAT_FORMATS = {".exr", ".tif", ".tiff"}
CODE_FORMATS = {".png", ".jpg", ".jpeg"}      # 8-bit (PNG: or 16-bit) code values in [0, 1]
HUE_SCALE = 360.0                              # H is stored as H / 360 in integer files
#: grey spaces: in 8/16-bit files Y is stored sRGB-encoded, as a grey display image (PNG's own
#: reading, and what viewers show), and decoded on reading (linear Y codes had shown too dark)
GREY_SPACES = ("y", "y709")


#: TIFF and JPEG keep neither phongcl:colour_space nor channel names (OpenImageIO writes R G B A):
#: the space goes into their ImageDescription as "phongcl:colour_space=<space>" (an HSV TIFF had been
#: read back as rgb, a grey coming back blue)
DESCRIBED_FORMATS = (".tif", ".tiff", ".jpg", ".jpeg")
SPACE_DESCRIPTION = "phongcl:colour_space="


def guess_space(names: list[str], stored: str | None, is_float: bool) -> str:
    """A file's colour space: the one it records (`stored`: recorded()'s phongcl:colour_space, an
    attribute or, in TIFF and JPEG, a description's word), else its channel names (H S V, Y I Q,
    C M Y), else linear rgb for float files and sRGB for integer (display) files."""
    if stored and stored.lower() in CHANNELS:
        return stored.lower()
    have = set(names)
    if {"H", "S", "V"} <= have:
        return "hsv"
    if {"Y", "I", "Q"} <= have:
        return "yiq"
    if {"C", "M", "Y"} <= have:
        return "cmy"
    return "rgb" if is_float else "srgb"      # a one- or two-channel file is grey only when told so


#: spaces whose channels a premultiplied file can hold (colour times coverage): RGB and grey, linear or
#: encoded; an HSV, YIQ, CMY or log "times alpha" means nothing, so such a file's values are kept
PREMULTIPLIABLE = ("rgb", "srgb", "gamma") + GREY_SPACES


def associated_alpha(spec, path) -> bool:
    """Whether a TIFF's colour is premultiplied by its alpha (TIFF's ExtraSamples = 1, associated,
    OpenImageIO's default for TIFF; 2, unassociated, gives tiff:UnassociatedAlpha, as phongcl writes
    them). read_image asks OpenImageIO for the stored values, so such a file's colour comes back
    premultiplied (it had been taken as straight: multiplied by alpha twice). PNG is straight by its
    specification; an EXR's premultiplication is convert_file's (it depends on the space)."""
    return (Path(path).suffix.lower() in (".tif", ".tiff") and spec.alpha_channel >= 0
            and not spec.get_int_attribute("tiff:UnassociatedAlpha", 0))


def read_space_image(path, src: str | None = None, *, with_spec: bool = False):
    """An image file as (H, W, channels of the space [+ A]) float32 and its space (given or guessed),
    and with_spec its OpenImageIO ImageSpec. Channels are picked by name where the file names them,
    else by position; H is rescaled from [0, 1] to degrees in integer files."""
    pixels, names, spec = read_image(path, with_spec=True)
    if {"RY", "BY"} & set(names):        # OpenEXR's luminance/chroma: by position, Y RY BY had been taken as R G B
        raise ColourError(f"{path}: luminance/chroma channels ({' '.join(names)}): expected R G B (or a space's "
                          "own channel names); convert it to RGB first")
    # values, not code values: floats, and an EXR's integers (images.read_image reads them as such:
    # an all-UINT EXR had been guessed srgb); other integer files hold codes in [0, 1] at any depth
    is_float = Path(path).suffix.lower() == ".exr" or str(spec.format) in ("float", "half", "double")
    space = check_space(src) if src else guess_space(names, recorded(spec).get("phongcl:colour_space"), is_float)
    want = CHANNELS[space]
    n = len(want)
    if all(w in names for w in want):
        index = [names.index(w) for w in want] + ([names.index("A")] if "A" in names else [])
        pixels = pixels[..., index]
    elif len(names) not in (n, n + 1):
        hint = " (a grey image converts with --from y)" if n == 3 and len(names) in (1, 2) else ""
        raise ColourError(f"{path}: has {len(names)} channel(s) ({' '.join(names)}), but colour space {space} "
                          f"needs {n} ({' '.join(want)}) or {n + 1} with alpha{hint}")
    elif len(names) == n + 1 and "A" in names:      # by position, but alpha by its name (EXR sorts A first)
        pixels = pixels[..., [k for k, name in enumerate(names) if name != "A"] + [names.index("A")]]
    if pixels.shape[-1] == n + 1 and space in PREMULTIPLIABLE and associated_alpha(spec, path):
        alpha = pixels[..., n:]                   # premultiplied (as stored) -> straight, as PNG holds it
        pixels = np.concatenate([np.where(alpha > 0, pixels[..., :n] / np.where(alpha > 0, alpha, 1.0), 0.0),
                                 alpha], axis=-1).astype(np.float32)
    if space == "hsv" and not is_float:
        pixels = pixels.copy()
        pixels[..., 0] *= HUE_SCALE
    if space in GREY_SPACES and not is_float and grey_codes_are_srgb(spec, Path(path).suffix):   # as RGB ones
        pixels = pixels.copy()
        pixels[..., 0] = reference.srgb_decode(pixels[..., 0])
    pixels = np.ascontiguousarray(pixels)
    return (pixels, space, spec) if with_spec else (pixels, space)


def recorded(spec) -> dict:
    """The phongcl: values a file records (phongcl:colour_space, phongcl:gamma, phongcl:log_stops,
    phongcl:grey_transfer), as text: its attributes (EXR; PNG keeps the text ones), else the
    key=value words of its ImageDescription (TIFF and JPEG keep no other attribute)."""
    words = str((spec.getattribute("ImageDescription") or "") if spec is not None else "")
    if not words.startswith(SPACE_DESCRIPTION):      # another program's free text: not ours to read
        words = ""
    found = dict(w.split("=", 1) for w in words.split() if w.startswith("phongcl:") and "=" in w)
    for name in ("phongcl:colour_space", "phongcl:gamma", "phongcl:log_stops", "phongcl:grey_transfer"):
        value = spec.getattribute(name) if spec is not None else None
        if value is not None:
            found[name] = str(value)
    return found


def grey_codes_are_srgb(spec, suffix: str = ".png") -> bool:
    """Whether an 8/16-bit grey file holds sRGB codes: yes, as display files do (and phongcl writes,
    phongcl:grey_transfer=srgb), except a phongcl grey PNG or JPEG from before that rule (its colour
    space recorded, no transfer): linear Y codes. (phongcl never wrote integer TIFFs.)"""
    found = recorded(spec)
    legacy = suffix.lower() in CODE_FORMATS and found.get("phongcl:colour_space") in GREY_SPACES
    return found.get("phongcl:grey_transfer") == "srgb" or not legacy


def recorded_options(spec, space: str) -> dict:
    """gamma / log_stops that a file in `space` records (see recorded), for decoding it."""
    found, out = recorded(spec), {}
    try:
        if space == "gamma" and "phongcl:gamma" in found:
            out["gamma"] = float(found["phongcl:gamma"])
        if space == "log" and "phongcl:log_stops" in found:
            low, high = (float(v) for v in found["phongcl:log_stops"].replace(",", " ").split())
            out["log_stops"] = (low, high)
    except ValueError:
        pass                                     # unreadable: the defaults
    return out


def _attributes(space: str, exposure: float, gamma: float, log_stops) -> dict:
    """The phongcl: attributes of an image in `space`, as text where a reader needs them back (PNG
    keeps text attributes only; recorded reads them)."""
    attrs = {"phongcl:colour_space": space, "phongcl:exposure": float(exposure)}
    if space == "gamma":
        attrs["phongcl:gamma"] = repr(float(gamma))
    if space == "log":
        attrs["phongcl:log_stops"] = f"{float(log_stops[0])!r} {float(log_stops[1])!r}"
    return attrs


#: options of a colour-space output and the formats they apply to (others are refused, not ignored)
SPACE_FORMAT_OPTIONS = {"--half": (".exr",), "--compression": (".exr",), "--bits": (".png", ".jpg", ".jpeg")}


def check_space_output(path, space: str, bits: int = 8, options=()) -> str:
    """Fail before any work if an image in `space` cannot be written to `path` (format, bits, a
    signed space in an integer file, a missing folder, one of `options`, the names of the
    SPACE_FORMAT_OPTIONS given, that does not apply to the format); returns the checked space name."""
    from .images import OutputError, output_folder

    space = check_space(space)
    path = Path(path)
    suffix = path.suffix.lower()
    output_folder(path)
    if suffix not in FLOAT_FORMATS and suffix not in CODE_FORMATS:
        raise OutputError(f"{path}: unknown output format {suffix or '(none)'}: expected .exr, .tif, .png or .jpg")
    for name in options:
        formats = SPACE_FORMAT_OPTIONS.get(name)
        if formats is not None and suffix not in formats:
            raise OutputError(f"{path}: {name} applies only to {'/'.join(f[1:].upper() for f in formats)} "
                              f"outputs in a colour space, not to {suffix}")
    if suffix in FLOAT_FORMATS:
        return space
    if space == "yiq":
        raise ColourError(f"{path}: yiq has signed I and Q channels, which {suffix} cannot hold: write .exr or .tif")
    if space == "hsv" and suffix in (".jpg", ".jpeg"):
        raise ColourError(f"{path}: hsv in a JPEG: its lossy chroma averages neighbouring hues across the "
                          "0/360 wrap (a red comes back blue): write .png, .exr or .tif")
    if bits not in (8, 16) or (bits == 16 and suffix != ".png"):
        raise ColourError(f"{path}: --bits {bits}: expected 8, or 16 for .png")
    return space


def write_space_image(path, pixels: np.ndarray, space: str, *, bits: int = 8, attributes: dict | None = None,
                      exposure: float = 0.0, gamma: float = DEFAULT_GAMMA, log_stops=DEFAULT_LOG_STOPS,
                      source=None, half: bool = False, compression: str = "zip", window=None,
                      background=(0.0, 0.0, 0.0)) -> None:
    """Write an image that is in `space` (channels of the space [+ A]), atomically.

    EXR and TIFF: float32 values as they are, EXR channels named for the space (H S V, Y I Q, C M Y,
    Y, R G B) and the space recorded in the attribute phongcl:colour_space. PNG/JPEG: code values
    clamped to [0, 1] and quantised (H as H/360); linear rgb is not a code value, so it is written
    sRGB-encoded; YIQ is refused (I and Q are signed).
    EXR only: `source`, an input's ImageSpec whose windows, pixel aspect and metadata the file keeps
    (images.carry_header); `half` channels; `compression` (compositing.EXR_COMPRESSIONS). Other
    formats: `window` (images.image_window), the display window the pixels are placed in, around
    them what a background pixel holds: `background` (linear RGB, the exposure already in it)
    converted to the space, at alpha 0.
    """
    from .images import in_display_window, write_channels

    path = Path(path)
    options = [name for name, given in (("--half", half),
                                        ("--compression", compression != OUTPUT_DEFAULTS["--compression"])) if given]
    space = check_space_output(path, space, bits, options=options)
    suffix = path.suffix.lower()
    pixels = np.asarray(pixels, np.float32)
    names = list(CHANNELS[space]) + (["A"] if pixels.shape[-1] == len(CHANNELS[space]) + 1 else [])
    attrs = {**_attributes(space, exposure, gamma, log_stops), **(attributes or {})}
    stored = "srgb" if space == "rgb" and suffix in CODE_FORMATS else space   # linear rgb is no code value
    if space in GREY_SPACES and suffix in CODE_FORMATS:
        attrs["phongcl:grey_transfer"] = "srgb"          # Y as sRGB codes (grey_codes_are_srgb)
    if suffix in DESCRIBED_FORMATS:          # TIFF, JPEG: no custom attributes survive (DESCRIBED_FORMATS)
        words = [f"{name}={str(attrs[name]).replace(' ', ',')}" for name in
                 ("phongcl:gamma", "phongcl:log_stops", "phongcl:grey_transfer") if name in attrs]
        attrs["ImageDescription"] = " ".join([SPACE_DESCRIPTION + stored, *words])
    given = pixels
    if suffix != ".exr" and window is not None:
        fill = reference.convert(np.asarray(background, np.float64).reshape(1, 3), "rgb", space, gamma=gamma,
                                 log_stops=log_stops)[0]
        pixels = in_display_window(pixels, window, np.append(fill, 0.0)[:pixels.shape[-1]])
    if suffix in FLOAT_FORMATS:
        if suffix == ".exr":
            check_compression(path, compression)
            write_channels(path, pixels, names, attributes=attrs, pixel_type="half" if half else "float",
                           compression=compression, source=source)
        else:                 # TIFF: straight alpha, as every file but a linear EXR holds it (OpenImageIO's
            # default is associated, which read_space_image un-premultiplies: a round trip had doubled it)
            write_channels(path, pixels, names, attributes={**attrs, "oiio:UnassociatedAlpha": 1})
        return
    code = pixels.copy() if pixels is given else pixels     # a placed frame is already a new array
    if space == "rgb":
        code[..., :3] = reference.srgb_encode(code[..., :3])
        attrs["phongcl:colour_space"] = space = stored
    if space == "hsv":
        code[..., 0] /= HUE_SCALE
    if space in GREY_SPACES:
        code[..., 0] = reference.srgb_encode(code[..., 0])
    if suffix != ".png" and names[-1] == "A":           # JPEG has no alpha
        code, names = code[..., :-1], names[:-1]
    if space == "srgb":
        attrs["oiio:ColorSpace"] = "sRGB"
    attrs["oiio:UnassociatedAlpha"] = 1      # code values as given: OIIO must not divide them by alpha
    write_channels(path, np.clip(code, 0.0, 1.0), names, attributes=attrs,
                   pixel_type="uint8" if bits == 8 else "uint16")


def _surround_background(spec, src: str) -> np.ndarray:
    """Linear RGB of what a background pixel of this file holds (a display frame's surround): a
    phongcl file's recorded [shading].background, times the exposure its --space output applied (an
    rgb EXR records none: its EXR was written without one); black for other files."""
    background = np.asarray(file_background(spec), np.float64)
    if src != "rgb" and spec is not None:
        try:
            stops = float(json.loads(spec.get_string_attribute("phongcl:settings", ""))["output"]["exposure"])
        except (ValueError, KeyError, TypeError):
            stops = 0.0
        background = background * 2.0 ** stops
    return background


def exposed_settings(spec, scale: float) -> str:
    """A phongcl EXR's phongcl:settings JSON with its [shading].background times `scale`: what the
    composite's background is after an exposure scaled the whole image."""
    settings = json.loads(spec.get_string_attribute("phongcl:settings", "{}"))
    shading = settings.setdefault("shading", {})
    shading["background"] = [float(v) * scale for v in file_background(spec)]
    return json.dumps(settings)


def convert_file(input_path, output_path, dst: str, src: str | None = None, *, device=None, bits: int = 8,
                 exposure: float = 0.0, gamma: float | None = None, log_stops=None,
                 report: dict | None = None) -> tuple[str, str]:
    """Read an image, convert it on the device, write it (see write_space_image). Returns (src, dst);
    `report` (a dict) gets "nan_pixels": the input's pixels with a NaN colour channel (they stay NaN,
    colour_reference's rule; an 8/16-bit file stores them as 0).

    An EXR output keeps an EXR input's data and display windows, pixel aspect and metadata. Alpha:
    a linear rgb EXR holds premultiplied colour (OpenEXR's convention; a phongcl EXR with a non-black
    [shading].background, the colour composited over it: its phongcl:settings say which); every
    other file, and every other space (`phongcl shade --space`), straight colour. So converting out
    of a linear rgb EXR un-premultiplies (compositing.unpremultiply), into one premultiplies (over
    black: straight colour at alpha 0 is no light, so additive light at alpha 0 does not survive a
    trip through a straight space), and a JPEG (no alpha) keeps the colour as the input holds it
    (from a linear EXR the composited colour, as `phongcl shade -o x.jpg` writes it; from a
    straight-alpha file, the straight colour). rgb EXR to rgb EXR keeps the composite and the
    input's phongcl:settings and sceneText; an exposure scales the whole composite, background
    included (as a JPEG of it shows it), and the settings' background with it.

    gamma, log_stops: None takes the value the input records for its own space (recorded_options:
    a file this module wrote, any format), else the default; a given value applies to both sides.
    EXR to EXR keeps the input's header but not its phongcl: attributes (but for rgb to rgb its
    settings), which describe the input's pixels, not the output's."""

    dst = check_space(dst)
    pixels, src, spec = read_space_image(input_path, src, with_spec=True)
    in_suffix, out_suffix = Path(input_path).suffix.lower(), Path(output_path).suffix.lower()
    window = image_window(spec)                      # a display file holds the display window
    check_output_size(output_path, *((window[4], window[5]) if out_suffix != ".exr" else pixels.shape[1::-1]))
    for name, value, space in (("gamma", gamma, "gamma"), ("log_stops", log_stops, "log")):
        if value is not None and space not in (src, dst):     # refused, not ignored
            raise ColourError(f"{output_path}: {name} (--{name.replace('_', '-')}) applies to the {space} space, "
                              f"not to {src} -> {dst}")
    stored = recorded_options(spec, src)
    gamma = stored.get("gamma", DEFAULT_GAMMA) if gamma is None else gamma
    log_stops = stored.get("log_stops", DEFAULT_LOG_STOPS) if log_stops is None else log_stops
    options = dict(exposure=exposure, gamma=gamma, log_stops=log_stops)
    if dst == "rgb" and out_suffix in CODE_FORMATS:
        dst = "srgb"          # a display file holds code values: encode on the device, not after
    has_alpha = pixels.shape[-1] == len(CHANNELS[src]) + 1
    if report is not None:
        report["nan_pixels"] = int(np.isnan(pixels[..., :len(CHANNELS[src])]).any(axis=-1).sum())
    premultiplied_in = has_alpha and src == "rgb" and in_suffix == ".exr"
    premultiplied_out = has_alpha and dst == "rgb" and out_suffix == ".exr"
    background = file_background(spec) if premultiplied_in else (0.0, 0.0, 0.0)
    # rgb EXR to rgb EXR keeps the composite (an exposure scales it whole, background included, as
    # for a JPEG of it; the kept phongcl:settings then name the exposed background)
    if premultiplied_in and not premultiplied_out and out_suffix not in (".jpg", ".jpeg"):
        unpremultiply(pixels, background)
    out = convert(pixels, src, dst, device=device, **options)
    if premultiplied_out and not premultiplied_in:
        out[..., :3] *= out[..., 3:4]           # straight colour at alpha 0 is no light: 0
    attrs = {"phongcl:source": str(input_path)}
    if has_alpha and out_suffix in (".png", ".tif", ".tiff"):
        attrs["oiio:UnassociatedAlpha"] = 1           # straight: OIIO must not un-premultiply it again
    header = None
    if in_suffix == ".exr" and out_suffix == ".exr":
        import OpenImageIO as oiio
        header = oiio.ImageSpec(spec)
        keep = ("phongcl:settings", "phongcl:sceneText") if premultiplied_in and premultiplied_out else ()
        for attr in [a.name for a in header.extra_attribs if a.name.startswith("phongcl:") and a.name not in keep]:
            header.erase_attribute(attr)
        if keep and exposure and any(background):
            header.attribute("phongcl:settings", exposed_settings(spec, 2.0 ** exposure))
    write_space_image(output_path, out, dst, bits=bits, attributes=attrs, source=header,
                      window=None if out_suffix == ".exr" else window,
                      background=tuple(2.0 ** check_exposure(exposure) * _surround_background(spec, src)),
                      **options)
    return src, dst
