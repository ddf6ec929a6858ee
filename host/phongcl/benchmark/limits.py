"""Device limits measured by the suite itself (kernels/limits.cl, kernels/bench_pow.cl).

Each function runs its kernel once and returns seconds from the OpenCL profiling event along with
the work done, so the suite can time it over several rounds and take a median.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyopencl as cl

from ..runtime import Runtime, event_seconds, get_runtime
from ..shading import POW_DEFINES

FMA_CHAINS = 8
FMA_LANES = 16


@dataclass
class Measurement:
    seconds: float      # device time of one run, from profiling events
    work: float         # FLOPs or bytes done in that run

    @property
    def rate(self) -> float:
        return self.work / self.seconds


class FmaPeak:
    """FP32 FMA throughput: independent float16 chains of x*a + b, FLOPs counted 2 per lane."""

    def __init__(self, device=None, work_items: int | None = None, iterations: int = 2048):
        self.rt: Runtime = get_runtime(device)
        units = self.rt.info.compute_units
        # Enough work-items that every compute unit has many work-groups (8192 per unit, >= 16384).
        self.work_items = work_items or max(16384, 8192 * units)
        self.iterations = iterations
        self.kernel = self.rt.kernel("limits.cl", "fma_peak", {"CHAINS": FMA_CHAINS})
        self.out = self.rt.empty(self.work_items * 4)

    @property
    def flops(self) -> float:
        return 2.0 * FMA_LANES * FMA_CHAINS * self.iterations * self.work_items

    def run(self) -> Measurement:
        event = self.kernel(self.rt.queue, (self.work_items,), None, self.out, np.float32(0.999999),
                            np.float32(1e-6), np.int32(self.iterations))
        return Measurement(event_seconds(event), self.flops)


class CopyBandwidth:
    """Device memory copy: a float4 copy kernel, and clEnqueueCopyBuffer, bytes = read + write."""

    def __init__(self, device=None, nbytes: int = 128 * 2**20):
        self.rt: Runtime = get_runtime(device)
        self.nbytes = nbytes // 16 * 16
        src = np.arange(self.nbytes // 4, dtype=np.float32)
        self.src = self.rt.buffer(src)
        self.dst = self.rt.empty(self.nbytes)
        self.kernel = self.rt.kernel("limits.cl", "copy_float4")

    def run_kernel(self) -> Measurement:
        event = self.kernel(self.rt.queue, (self.nbytes // 16,), None, self.src, self.dst)
        return Measurement(event_seconds(event), 2.0 * self.nbytes)

    def run_enqueue_copy(self) -> Measurement:
        event = cl.enqueue_copy(self.rt.queue, self.dst, self.src, byte_count=self.nbytes)
        return Measurement(event_seconds(event), 2.0 * self.nbytes)

    def check(self) -> bool:
        out = np.empty(self.nbytes // 4, np.float32)
        cl.enqueue_copy(self.rt.queue, out, self.dst)
        self.rt.queue.finish()
        return bool(np.array_equal(out, np.arange(self.nbytes // 4, dtype=np.float32)))


class PowKernel:
    """spec_pow of pow.h with one POW_IMPL: accuracy against float64, and cost per evaluation."""

    def __init__(self, impl: str, device=None, samples: int = 1 << 16, speed_items: int = 1 << 20):
        self.rt: Runtime = get_runtime(device)
        self.impl = impl
        defines = {"POW_IMPL": POW_DEFINES[impl]}
        self.eval_kernel = self.rt.kernel("bench_pow.cl", "pow_eval", defines)
        self.speed_kernel = self.rt.kernel("bench_pow.cl", "pow_speed", defines)
        # Bases: cosines of angles 0..90 degrees (where highlights live), plus 0 and 1 exactly.
        angles = np.linspace(0.0, np.pi / 2, samples - 2)
        self.x = np.concatenate([[0.0, 1.0], np.cos(angles)]).astype(np.float32)
        self.x_buf = self.rt.buffer(self.x)
        self.out_buf = self.rt.empty(self.x.nbytes)
        self.speed_items = speed_items
        self.speed_x = self.rt.buffer(np.linspace(0.5, 1.0, speed_items, dtype=np.float32))
        self.speed_out = self.rt.empty(speed_items * 4)

    def values(self, n: float) -> np.ndarray:
        self.eval_kernel(self.rt.queue, (self.x.size,), None, self.x_buf, np.float32(n), self.out_buf)
        out = np.empty_like(self.x)
        cl.enqueue_copy(self.rt.queue, out, self.out_buf)
        self.rt.queue.finish()
        return out

    def max_error(self, n: float) -> tuple[float, float]:
        """(max absolute error, max error relative to x^n where x^n >= 1e-3) against float64 x^n."""
        exact = np.power(self.x.astype(np.float64), float(n))
        got = self.values(n).astype(np.float64)
        absolute = float(np.max(np.abs(got - exact)))
        big = exact >= 1e-3
        relative = float(np.max(np.abs(got[big] - exact[big]) / exact[big])) if big.any() else 0.0
        return absolute, relative

    def run_speed(self, n: float) -> Measurement:
        """One run of pow_speed; work = number of x^n evaluated."""
        event = self.speed_kernel(self.rt.queue, (self.speed_items,), None, self.speed_x, np.float32(n),
                                  self.speed_out)
        return Measurement(event_seconds(event), 16.0 * self.speed_items)
