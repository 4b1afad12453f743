"""Command line: ``underactuated generate | info | scenarios | run | polish | sweep | bench | show``
(also ``python -m underactuated``): ``parser`` builds the arguments, ``commands`` runs them, ``main``
turns errors into one line and an exit code."""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

from ..exceptions import Terminated, UnderactuatedError
from .parser import build_parser

__all__ = ["build_parser", "main"]


def _terminate(signum: int, frame: Any) -> None:
    raise Terminated()


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    main_thread = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGTERM, _terminate) if main_thread else None
    try:
        return _run(args)
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, old)


def _run(args: Any) -> int:
    try:
        return int(args.func(args) or 0)
    except UnderactuatedError as exc:
        print(f"underactuated {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. an output folder that does not exist
        print(f"underactuated {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except (RecursionError, OverflowError, MemoryError) as exc:  # input no check caught: still one line
        reason = " ".join(str(exc).split()) or "out of memory"
        print(
            f"underactuated {args.command}: error: {type(exc).__name__} ({reason}): an input nests too deeply "
            "or holds numbers too large for it",
            file=sys.stderr,
        )
        return 2
    except Terminated:  # SIGTERM outside a search (which stops cleanly by itself)
        print(f"underactuated {args.command}: interrupted by SIGTERM", file=sys.stderr)
        return 143
    except KeyboardInterrupt:  # outside a search (which stops cleanly by itself)
        print(f"underactuated {args.command}: interrupted", file=sys.stderr)
        return 130
