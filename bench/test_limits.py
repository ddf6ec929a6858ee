"""Re-export of phongcl.benchmark.suite.test_limits, so `pytest bench/` runs it too."""
from phongcl.benchmark.suite.test_limits import *  # noqa: F401,F403
