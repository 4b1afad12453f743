"""Command line: ``underactuated generate | info | scenarios | run | polish | sweep | bench | show``
(also ``python -m underactuated``): ``parser`` builds the arguments, ``commands`` runs them, ``main``
turns errors into one line and an exit code."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from ..exceptions import UnderactuatedError
from .parser import build_parser

__all__ = ["build_parser", "main"]


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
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
    except KeyboardInterrupt:  # outside a search (which stops cleanly by itself)
        print(f"underactuated {args.command}: interrupted", file=sys.stderr)
        return 130
