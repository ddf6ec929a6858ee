"""OpenCL devices, contexts and the program cache.

One `Runtime` per device: a context, an in-order queue with profiling enabled, and the programs
built for it (shared by every thread; their kernel objects, whose arguments are state, per
thread). Programs are built once per process and keyed by their full source text (headers
inlined) and build options, so a changed kernel, header or option can never reuse a stale binary;
across processes pyopencl's and PoCL's own caches key on the same text.

Device choice: `device=` argument, else the PHONGCL_DEVICE environment variable, else the PoCL CPU
device (from pip's pocl-binary-distribution), else the first device found. A device is named by its
index in `list_devices()` or by a case-insensitive substring of "platform: device".
"""
from __future__ import annotations

import hashlib
import os
import re
import threading
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import pyopencl as cl

from .environment import POCL_DEFAULTS  # noqa: F401  (PoCL's defaults, set before it starts: see there)

ENV_DEVICE = "PHONGCL_DEVICE"
CL_STD = "-cl-std=CL1.2"


def compile_options(defines: dict | None = None, options: tuple[str, ...] = ()) -> list[str]:
    """The OpenCL compiler options of a program: -cl-std, the extra options, then -D defines (a None
    value: defined without one), sorted. OpenCL C 1.2 everywhere, so a kernel that builds here
    builds on any 1.2+ implementation (PoCL would otherwise accept 2.0/3.0 features that older GPU
    drivers reject)."""
    opts = list(options) if any(o.startswith("-cl-std=") for o in options) else [CL_STD, *options]
    for key, value in sorted((defines or {}).items()):
        opts.append(f"-D{key}" if value is None else f"-D{key}={value}")
    return opts


class DeviceError(RuntimeError):
    """No OpenCL device matches what was asked for, or the device cannot hold what was asked of it."""


class KernelBuildError(RuntimeError):
    """An OpenCL program failed to build; the message carries the file name and the compiler log."""


def kernel_dir() -> Path:
    """The folder holding the .cl and .h sources (package data of phongcl.kernels); looked up once
    (importlib.resources took ~0.08 ms of every program lookup)."""
    global _KERNEL_DIR
    if _KERNEL_DIR is None:
        _KERNEL_DIR = Path(str(resources.files("phongcl.kernels")))
    return _KERNEL_DIR


_KERNEL_DIR: Path | None = None


_INCLUDE = re.compile(r'^[ \t]*#[ \t]*include[ \t]*"([^"]+)"[ \t]*$', re.MULTILINE)


_SOURCES: dict[Path, tuple[tuple, str]] = {}    # kernels/NAME -> (files read (see _read), expanded text)
#: a file whose modification time is within this of the last time its contents were compared is
#: compared again (git's "racily clean" rule): a rewrite within the clock's tick keeps its mtime, and a
#: file server's clock may run behind this host's (minutes, not more, where NTP runs)
RACY_NS = 600_000_000_000


def load_source(name: str) -> str:
    """Source of kernels/NAME with every `#include "x.h"` inlined (recursively, once per chain).

    Inlining here, rather than passing -I to the compiler, makes the program text the whole
    truth: the caches key on it, so an edited header always triggers a rebuild. The expansion is
    kept and reused while every file it was made of is unchanged (expanding them again: ~0.7 ms of
    every shade call). Unchanged: the same size, inode and modification time, and for a file modified
    within RACY_NS of the last comparison of its contents (a rewrite within the clock's tick keeps
    its mtime; a file server's clock may lag) the same contents, compared again. Only stat() for
    files older than that (reading each file at every lookup had taken ~0.2 ms of every colour
    conversion call): an installed package's, or a checkout's ten minutes after its last edit.
    """
    path = kernel_dir() / name
    cached = _SOURCES.get(path)
    if cached is not None and _unchanged(cached[0]):
        return cached[1]
    files: list[list] = []
    text = _expand(name, frozenset(), files)
    _SOURCES[path] = (tuple(files), text)
    return text


def _signature(st: os.stat_result) -> tuple:
    return st.st_mtime_ns, st.st_size, st.st_ino


def _read(path: Path) -> list:
    """[path, text, stat signature, wall-clock ns of the contents' last comparison]: the time and
    stat come first, so that a write during the read shows up as a changed or a racy file."""
    read_at = time.time_ns()
    signature = _signature(path.stat())
    return [path, path.read_text(), signature, read_at]


def _unchanged(files: tuple) -> bool:
    try:
        for record in files:
            path, text, signature, compared_at = record
            st = path.stat()
            if _signature(st) != signature:
                return False
            if st.st_mtime_ns >= compared_at - RACY_NS:          # racy: compare the contents again
                now = time.time_ns()
                if path.read_text() != text:
                    return False
                record[3] = now                # older than RACY_NS at a later look: stat() alone then
        return True
    except OSError:                        # a file gone: expand again, which names it
        return False


def _expand(name: str, seen: frozenset, files: list) -> str:
    path = kernel_dir() / name
    if name in seen:
        raise KernelBuildError(f"{path}: circular #include of {name}")
    record = _read(path)
    files.append(record)
    text = record[1]

    def expand(match: re.Match) -> str:
        inner = match.group(1)
        return f"/* ---- begin {inner} ---- */\n{_expand(inner, seen | {name}, files)}\n/* ---- end {inner} ---- */"

    return _INCLUDE.sub(expand, text)


@dataclass
class DeviceInfo:
    index: int
    platform: str
    name: str
    version: str
    compute_units: int
    device_type: str
    global_mem_bytes: int
    device: cl.Device = field(repr=False)

    @property
    def label(self) -> str:
        return f"{self.platform}: {self.name}"


#: the process that started OpenCL (first device query): a child forked after that inherits PoCL's
#: state without its worker threads, and its first kernel waited forever
_OPENCL_PID: int | None = None


def _forked_child_error() -> DeviceError:
    return DeviceError("OpenCL was started in the parent of this forked process, where it cannot run "
                       "(a kernel would wait forever): start worker processes with 'spawn' or "
                       "'forkserver' (multiprocessing.get_context), or use OpenCL in the children only")


def _refuse_forked_child() -> None:
    """DeviceError in a process forked after OpenCL started in its parent."""
    global _OPENCL_PID
    if _OPENCL_PID is None:
        _OPENCL_PID = os.getpid()
    elif _OPENCL_PID != os.getpid():
        raise _forked_child_error()


_DEVICES: list[DeviceInfo] | None = None


def list_devices() -> list[DeviceInfo]:
    """Every OpenCL device of every platform, in a stable order (platform, then device). Listed once
    per process (the ICD loader fixes the platforms when it starts; listing them again took ~0.17 ms
    of every get_runtime(), so of every colour conversion call)."""
    global _DEVICES
    _refuse_forked_child()
    if _DEVICES is not None:
        return list(_DEVICES)
    out: list[DeviceInfo] = []
    try:
        platforms = cl.get_platforms()
    except cl.Error:
        return out
    for platform in platforms:
        try:
            devices = platform.get_devices()
        except cl.Error:
            continue
        for dev in devices:
            out.append(DeviceInfo(
                index=len(out), platform=platform.name.strip(), name=dev.name.strip(),
                version=dev.version.strip(), compute_units=dev.max_compute_units,
                device_type=device_type_name(dev.type), global_mem_bytes=dev.global_mem_size,
                device=dev))
    _DEVICES = out
    return list(out)


def device_type_name(bits: int) -> str:
    """"CPU", "GPU", "ACCELERATOR", "CUSTOM" (joined by " | " where several bits are set), from a
    device's type bits (pyopencl's to_string also names ALL, whose mask every type matches)."""
    names = [name for name in ("CPU", "GPU", "ACCELERATOR", "CUSTOM") if bits & getattr(cl.device_type, name, 0)]
    return " | ".join(names) or "DEFAULT"


def _is_pocl_cpu(info: DeviceInfo) -> bool:
    return "portable computing language" in info.platform.lower() and "CPU" in info.device_type.upper()


def select_device(spec: str | int | None = None) -> DeviceInfo:
    """The device named by `spec` (index or name substring), PHONGCL_DEVICE, or the default. A name
    matching devices of several platforms (implementations) is refused, unless it is the whole
    label, name or platform of one platform's devices; within one platform the first match is taken."""
    devices = list_devices()
    if not devices:
        raise DeviceError("no OpenCL device found (is pocl-binary-distribution installed?)")
    origin = ""                                      # where a bad value came from, for the message
    if spec is None or spec == "":
        spec = os.environ.get(ENV_DEVICE) or None
        origin = f"{ENV_DEVICE}={spec}: " if spec is not None else ""
    if spec is None:
        for info in devices:
            if _is_pocl_cpu(info):
                return info
        return devices[0]
    text = str(spec).strip()
    if not text:                                     # " " had matched every device's label
        raise DeviceError(f"{origin}expected a device index or a part of its name (see 'phongcl devices'), got {spec!r}")
    if text.isdigit():
        idx = int(text)
        if idx >= len(devices):
            raise DeviceError(f"{origin}device index {idx} out of range: {len(devices)} device(s) (0 to "
                              f"{len(devices) - 1}); see 'phongcl devices'")
        return devices[idx]
    # the label ("platform: device") or the device version, which names the implementation ("PoCL")
    matches = [d for d in devices if text.lower() in d.label.lower() or text.lower() in d.version.lower()]
    if not matches:
        names = "; ".join(f"{d.index}: {d.label}" for d in devices)
        raise DeviceError(f"{origin}no OpenCL device matches {text!r}; devices are {names}")
    platforms = {d.platform for d in matches}
    if len(platforms) > 1:                       # "xeon": PoCL's CPU device and Intel's runtime's
        exact = [d for d in matches if text.lower() in (d.label.lower(), d.name.lower(), d.platform.lower())]
        if len({d.platform for d in exact}) == 1:
            return exact[0]
        names = "; ".join(f"{d.index}: {d.label} ({d.version})" for d in matches)
        raise DeviceError(f"{origin}{text!r} matches devices of {len(platforms)} platforms: "
                          f"{names}; give the index or more of the name (see 'phongcl devices')")
    return matches[0]                  # one platform's devices ("pocl" with two PoCL devices): its first


@dataclass
class BuildRecord:
    source: str
    options: tuple[str, ...]
    seconds: float


class Runtime:
    """Context, profiling queue and program cache for one device."""

    def __init__(self, info: DeviceInfo):
        self.info = info
        self.pid = os.getpid()                       # the process it works in (a fork child's hangs)
        self.device = info.device
        self.context = cl.Context([self.device])
        self.queue = cl.CommandQueue(self.context, properties=cl.command_queue_properties.PROFILING_ENABLE)
        # Programs stay referenced here for the life of the runtime: PoCL crashed at the first
        # launch of a kernel whose Program had been garbage-collected.
        self._programs: dict[str, cl.Program] = {}
        self.builds: list[BuildRecord] = []
        # Kernels per thread (thread_kernel): thread-local, so a finished thread's kernels go with it
        # (a dict keyed by thread id had kept them for the runtime's life, and ids are reused).
        self._thread = threading.local()
        self._lock = threading.Lock()

    def program(self, source_name: str, defines: dict | None = None, options: tuple[str, ...] = ()) -> cl.Program:
        """Build (or fetch) kernels/SOURCE_NAME with -D defines and extra options."""
        return self.program_and_key(source_name, defines, options)[0]

    def program_and_key(self, source_name: str, defines: dict | None = None,
                        options: tuple[str, ...] = ()) -> tuple[cl.Program, str]:
        """`program`, and the key it is cached under (the hash of its source text and options)."""
        self.check_process()
        opts = compile_options(defines, options)
        source = load_source(source_name)
        key = hashlib.sha256((source + "\0" + "\0".join(opts)).encode()).hexdigest()
        prog = self._programs.get(key)     # built: no lock (a build in progress had held every lookup)
        if prog is not None:
            return prog, key
        with self._lock:                   # one build per program, also when threads ask at once
            prog = self._programs.get(key)
            if prog is not None:
                return prog, key
            t0 = time.perf_counter()
            try:
                prog = cl.Program(self.context, source).build(options=opts)
            except (cl.RuntimeError, cl.LogicError) as exc:
                raise KernelBuildError(
                    f"building kernels/{source_name} for {self.info.label} failed (options: {' '.join(opts) or 'none'}):\n{exc}"
                ) from None
            self.builds.append(BuildRecord(source_name, tuple(opts), time.perf_counter() - t0))
            self._programs[key] = prog
        return prog, key

    def kernel(self, source_name: str, kernel_name: str, defines: dict | None = None,
               options: tuple[str, ...] = ()) -> cl.Kernel:
        """A kernel of a cached program, itself cached (retrieving a kernel anew costs a clone), for
        the calling thread only (see thread_kernel)."""
        return self.kernels(source_name, (kernel_name,), defines, options)[0]

    def kernels(self, source_name: str, kernel_names: tuple[str, ...], defines: dict | None = None,
                options: tuple[str, ...] = ()) -> tuple[cl.Kernel, ...]:
        """Several kernels of one cached program (one program lookup), each as `kernel`'s."""
        prog, key = self.program_and_key(source_name, defines, options)
        return tuple(self.thread_kernel(prog, key, name) for name in kernel_names)

    def thread_kernel(self, prog: cl.Program, key: str, name: str, scalar_dtypes=None) -> cl.Kernel:
        """Kernel `name` of the program cached under `key`, one object per thread: a kernel's
        arguments are state (clSetKernelArg is the one OpenCL call that is not thread-safe on a
        shared object), so threads shading at once on one runtime must not set each other's, and a
        caller that keeps a kernel across threads must ask again on each (colour.Converter does).
        Keyed by the program's key, not its id(), which a later program could reuse. scalar_dtypes:
        set on the kernel when it is made (all its callers pass the same)."""
        self.check_process()
        cached = self._thread.__dict__.setdefault("kernels", {}).setdefault(key, {})
        kernel = cached.get(name)
        if kernel is None:
            kernel = cached[name] = cl.Kernel(prog, name)
            if scalar_dtypes is not None:
                kernel.set_scalar_arg_dtypes(scalar_dtypes)
        return kernel

    def check_process(self) -> None:
        """DeviceError when this Runtime, made in a parent process, is used in a forked child, where
        its queue would wait forever (every path that enqueues work or builds asks)."""
        if os.getpid() != self.pid:
            raise _forked_child_error()

    @property
    def build_seconds(self) -> float:
        return sum(b.seconds for b in self.builds)

    def _new_buffer(self, flags, nbytes: int, hostbuf=None) -> cl.Buffer:
        """cl.Buffer, with a failure (a size past the device's limits, no memory left) as a DeviceError
        that says what was asked and what the device has, instead of pyopencl's bare status code."""
        try:
            if hostbuf is None:
                return cl.Buffer(self.context, flags, size=nbytes)
            return cl.Buffer(self.context, flags, hostbuf=hostbuf)
        except cl.Error as exc:
            mib = 2.0 ** 20
            raise DeviceError(
                f"cannot create a device buffer of {nbytes / mib:.0f} MiB on {self.info.label} "
                f"({exc}): the device allows at most "
                f"{self.device.max_mem_alloc_size / mib:.0f} MiB per buffer (CL_DEVICE_MAX_MEM_ALLOC_SIZE) and has "
                f"{self.device.global_mem_size / mib:.0f} MiB of global memory (a smaller image needs less)") from None

    def buffer(self, array: np.ndarray, *, read_only: bool = True) -> cl.Buffer:
        flags = (cl.mem_flags.READ_ONLY if read_only else cl.mem_flags.READ_WRITE) | cl.mem_flags.COPY_HOST_PTR
        array = np.ascontiguousarray(array)
        return self._new_buffer(flags, array.nbytes, hostbuf=array)

    def empty(self, nbytes: int) -> cl.Buffer:
        return self._new_buffer(cl.mem_flags.READ_WRITE, max(int(nbytes), 4))

    @property
    def shares_host_memory(self) -> bool:
        """True where the device works on host memory itself (CPU devices such as PoCL): a buffer can
        then wrap a NumPy array (`wrap`) instead of holding a copy."""
        return bool(self.device.host_unified_memory)

    def wrap(self, array: np.ndarray, *, writable: bool = False) -> cl.Buffer:
        """A buffer over a C-contiguous array's own memory (CL_MEM_USE_HOST_PTR), for devices that
        share host memory: nothing is copied, and on PoCL the kernel then runs on the array's pages
        (NumPy asks for transparent huge pages on large arrays, PoCL's own buffers get 4 KB pages;
        measured 5-15% faster colour kernels). After a kernel wrote into it, `sync(buf, array)`."""
        if not array.flags.c_contiguous:
            raise ValueError("Runtime.wrap needs a C-contiguous array")
        flags = (cl.mem_flags.READ_WRITE if writable else cl.mem_flags.READ_ONLY) | cl.mem_flags.USE_HOST_PTR
        return self._new_buffer(flags, array.nbytes, hostbuf=array)

    def sync(self, buf: cl.Buffer, array: np.ndarray) -> None:
        """Make what the device wrote into a `wrap`ped buffer visible in its array (a map and unmap:
        no copy where the device shares host memory), and wait for the queue."""
        self.check_process()
        mapped, _ = cl.enqueue_map_buffer(self.queue, buf, cl.map_flags.READ, 0, array.shape, array.dtype)
        mapped.base.release(self.queue)
        self.queue.finish()


_RUNTIMES: dict[int, Runtime] = {}
_RUNTIMES_LOCK = threading.Lock()


def get_runtime(device: "str | int | DeviceInfo | Runtime | None" = None) -> Runtime:
    """The process-wide Runtime for a device (created on first use, once also when threads ask at
    once: unlocked, 16 first calls had made 2-3 contexts)."""
    _refuse_forked_child()
    if isinstance(device, Runtime):
        return device
    info = device if isinstance(device, DeviceInfo) else select_device(device)
    key = int(info.device.int_ptr)
    rt = _RUNTIMES.get(key)
    if rt is None:
        with _RUNTIMES_LOCK:
            rt = _RUNTIMES.get(key)
            if rt is None:
                rt = _RUNTIMES[key] = Runtime(info)
    return rt


def output_array(out, shape: tuple, inputs: dict | None = None, name: str = "out") -> np.ndarray:
    """The float32 array a kernel's result goes into: a new one (out None), or the caller's `out`,
    checked: a writable C-contiguous float32 array of exactly `shape`, sharing no memory with any of
    `inputs` ({what it is: array or None}), which the kernel would otherwise overwrite as it reads;
    `name` is the argument's name in the messages.
    Why `out` at all: a new array's pages are zeroed by the OS at their first write, which on a CPU
    device (zero copy: the kernel writes into the array itself) happens inside the kernel; at 4K that
    was a quarter to over a third of the 16-light shading kernel's time (bench/RESULTS.md, "A new
    output's pages"),
    which a caller doing the same work again (relighting, converting frames) need not pay."""
    if out is None:
        return np.empty(shape, np.float32)
    if not isinstance(out, np.ndarray):
        raise TypeError(f"{name}: expected a NumPy array, got {type(out).__name__}")
    shape = tuple(int(n) for n in shape)
    if out.shape != shape or out.dtype != np.float32 or not out.flags.c_contiguous or not out.flags.writeable:
        got = (f"{'' if out.flags.writeable else 'read-only '}{'' if out.flags.c_contiguous else 'non-contiguous '}"
               f"{out.dtype} array of shape {out.shape}")
        raise ValueError(f"{name}: expected a writable C-contiguous float32 array of shape {shape}, got a {got}")
    for what, array in (inputs or {}).items():
        if array is not None and np.may_share_memory(out, array):
            raise ValueError(f"{name}: shares memory with {what}; the kernel would overwrite an input")
    return out


def event_seconds(event: cl.Event) -> float:
    """Device time of a finished event from its profiling counters (nanoseconds -> seconds)."""
    event.wait()
    return (event.profile.end - event.profile.start) * 1e-9
