"""Re-export of phongcl.benchmark.suite.test_colour_bench, so `pytest bench/` runs it too."""
from phongcl.benchmark.suite.test_colour_bench import *  # noqa: F401,F403
