"""The benchmark suite behind `phongcl bench`: workloads, device limits, peers, FLOP counts, report.

    workload   the procedural spheres G-buffer and seeded, deterministic lights of each kind
    matrix     the cases of each preset (tiny, quick, results, full)
    flops      hand-written FLOP counts per pixel-light of every kernel variant
    limits     measured device limits: float16 FMA throughput and copy bandwidth (kernels/limits.cl)
    peers      what a Python user would pick instead: NumPy (the reference), Numba, Dr.Jit
    measure    timing one case: kernel time from profiling events, end to end, build time
    report     Markdown summary and PNG plots from pytest-benchmark's JSON
    runner     `phongcl bench`: runs the pytest-benchmark suite in phongcl.benchmark.suite
"""
