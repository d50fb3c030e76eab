"""argparse pieces every `shadelab` command shares.

A usage error is one line on stderr and exit code 2, like every other bad
input (argparse's default prints the whole usage block first).
"""

import argparse
import contextlib
import os
import sys
from collections.abc import Callable

from app.errors import one_line
from app.scene.contract import MAX_SIZE


class ArgumentParser(argparse.ArgumentParser):
    """argparse.ArgumentParser whose errors are one line: `PROG: error: MESSAGE`."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")

    def _print_message(self, message: str, file=None) -> None:  # type: ignore[override]
        # argparse swallows a write error here, so `--help > /dev/full` would exit 0 having
        # printed nothing: say so in one line on stderr and exit 2 instead.
        if not message:
            return
        file = file or sys.stderr
        try:
            file.write(message)
            file.flush()
        except (OSError, ValueError, AttributeError) as exc:
            if file is sys.stderr:
                raise SystemExit(2) from None
            with contextlib.suppress(OSError):  # the interpreter's last flush must not fail too
                os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else "closed"
            with contextlib.suppress(OSError, ValueError):
                print(f"{self.prog}: error: cannot write to standard output: {reason}",
                      file=sys.stderr, flush=True)
            raise SystemExit(2) from None

    def _parse_optional(self, arg_string: str):  # type: ignore[override]
        # `--size -1x5` is a bad value, not an unknown option "-1x5" ("expected one
        # argument"): no option here starts with a digit, so "-<digit>..." is a value.
        if len(arg_string) > 1 and arg_string[0] == "-" and arg_string[1].isdigit():
            return None
        return super()._parse_optional(arg_string)


def size_arg(text: str) -> tuple[int, int]:
    """argparse type for WxH (a window or an image)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH such as 800x600, got {text!r}") from None
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise argparse.ArgumentTypeError(f"width and height must be in 1..{MAX_SIZE}, got {text!r}")
    return w, h


def memory_arg(text: str) -> int:
    """argparse type for a memory size such as 8G or 512M (--max-memory)."""
    from app.scene.budget import parse_memory

    try:
        return parse_memory(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def memory_option(p: argparse.ArgumentParser, what: str) -> None:
    """--max-memory, the budget `what` is checked against before the work (app/scene/budget.py)."""
    p.add_argument("--max-memory", type=memory_arg, metavar="SIZE",
                   help=f"memory {what} may need, e.g. 8G (default: half the available memory)")


def int_in(lo: int, hi: int) -> Callable[[str], int]:
    """argparse type: an integer in lo..hi, the error naming what was typed."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be in {lo:,}..{hi:,}, got {text!r}")
        return value
    return parse
