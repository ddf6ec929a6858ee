"""The pytest-benchmark suite of `phongcl bench` (shipped inside the package so an installed
phongcl can run it; bench/ in the repository re-exports it for `pytest bench/`)."""
