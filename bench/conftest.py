"""`pytest bench/` runs the suite shipped in phongcl.benchmark.suite (what `phongcl bench` runs):
the hooks, options (--phongcl-preset, --phongcl-rounds, ...) and fixtures come from there."""
from phongcl.benchmark.plugin import *  # noqa: F401,F403
