"""Re-export of phongcl.benchmark.suite.test_speed_bench, so `pytest bench/` runs it too."""
from phongcl.benchmark.suite.test_speed_bench import *  # noqa: F401,F403
