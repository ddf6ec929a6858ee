"""Options, parametrization and fixtures of the suite live in phongcl.benchmark.plugin."""
from phongcl.benchmark.plugin import *  # noqa: F401,F403
