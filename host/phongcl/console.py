"""The `phongcl` command's entry point (setup.cfg's console script, and `python -m phongcl`). It is
light on purpose: Ctrl-C while the command's modules load (~0.2 s: NumPy, OpenImageIO, pyopencl)
exits with 130 and one line, as during the work (phongcl.cli.main), not with a traceback."""
import sys


def interrupted(exc: BaseException) -> bool:
    """Whether an exception is, or was raised while handling, a KeyboardInterrupt: a library's
    import can wrap the interrupt in another exception (`raise ImportError(...) from exc`)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def main(argv: list[str] | None = None) -> int:
    try:
        from .cli import main as command
    except BaseException as exc:                     # noqa: B036 (an interrupt, however wrapped)
        if not interrupted(exc):
            raise
        print("phongcl: interrupted", file=sys.stderr)
        return 130                                   # 128 + SIGINT, as shells report it
    return command(argv)
