"""The `phongcl` command's entry point (setup.cfg's console script, and `python -m phongcl`). It is
light on purpose: Ctrl-C while the command's modules load (~0.2 s: NumPy, OpenImageIO, pyopencl)
exits with 130 and one line, as during the work (phongcl.cli.main), not with a traceback."""
import sys


def main(argv: list[str] | None = None) -> int:
    try:
        from .cli import main as command
    except KeyboardInterrupt:
        print("phongcl: interrupted", file=sys.stderr)
        return 130                                   # 128 + SIGINT, as shells report it
    return command(argv)
