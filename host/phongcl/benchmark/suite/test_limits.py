"""Device limits measured here: FP32 FMA throughput, copy bandwidth, and each pow
implementation's cost per evaluation beside its max error against float64."""
from phongcl.benchmark import limits
from phongcl.benchmark.matrix import SHININESS, colour_image_bytes, limit_scale
from phongcl.benchmark.measure import event_rounds, rate_summary


def test_fma_peak(benchmark, rounds, device, preset):
    benchmark.group = "limits"
    peak = limits.FmaPeak(device, iterations=max(16, int(2048 * limit_scale(preset))))
    results = event_rounds(benchmark, peak.run, max(rounds, 7))
    benchmark.extra_info.update(kind="limit", limit="fma_flops", unit="FLOP/s", chains=limits.FMA_CHAINS,
                                lanes=limits.FMA_LANES, work_items=peak.work_items, iterations=peak.iterations,
                                **rate_summary(results))


def test_copy_bandwidth(benchmark, rounds, device, preset):
    benchmark.group = "limits"
    copy = limits.CopyBandwidth(device, nbytes=int(128 * 2**20 * limit_scale(preset)))
    results = event_rounds(benchmark, copy.run_kernel, max(rounds, 7))
    assert copy.check(), "copy kernel produced wrong data"
    enqueue = [copy.run_enqueue_copy() for _ in range(max(rounds, 7))]
    benchmark.extra_info.update(kind="limit", limit="copy_bytes", unit="B/s", nbytes=copy.nbytes,
                                **rate_summary(results),
                                enqueue_copy=rate_summary(enqueue))


def test_copy_bandwidth_colour_size(benchmark, rounds, device, preset):
    """The same copy kernel on the bytes of one colour case (a 1080p float32 RGB image): on a CPU
    whose last-level cache holds the image this is far faster than the 128 MiB copy, so the colour
    kernels are shown against both."""
    benchmark.group = "limits"
    copy = limits.CopyBandwidth(device, nbytes=colour_image_bytes(preset))
    results = event_rounds(benchmark, copy.run_kernel, max(rounds, 7))
    assert copy.check(), "copy kernel produced wrong data"
    benchmark.extra_info.update(kind="limit", limit="copy_bytes_colour", unit="B/s", nbytes=copy.nbytes,
                                **rate_summary(results))


def test_pow(benchmark, pow_impl, rounds, device, preset):
    benchmark.group = "pow"
    kernel = limits.PowKernel(pow_impl, device, speed_items=max(4096, int((1 << 20) * limit_scale(preset))))
    errors = {f"{ns:g}": kernel.max_error(ns) for ns in SHININESS}
    results = event_rounds(benchmark, lambda: kernel.run_speed(32.0), rounds)
    summary = rate_summary(results)
    benchmark.extra_info.update(kind="pow", impl=pow_impl, unit="pow/s", shininess_speed=32.0,
                                max_abs_error={k: v[0] for k, v in errors.items()},
                                max_rel_error={k: v[1] for k, v in errors.items()},
                                ns_per_pow=1e9 / summary["rate_median"], **summary)
