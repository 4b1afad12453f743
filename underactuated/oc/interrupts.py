"""SIGINT and SIGTERM during a polish: ``Interrupts`` records them while FDDP runs (an exception
cannot pass through crocoddyl's C++), and ``PolishInterrupted`` is what ``polish`` raises then."""

from __future__ import annotations

import signal
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np


class PolishInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped a polish (``polish``) between two FDDP iterations.

    A ``KeyboardInterrupt``, not an error (as ``RunInterrupted``): a caller's ``except Exception``
    does not swallow it. Nothing is replayed or written.

    Attributes: ``signal`` (its name), ``exit_code`` (130 for SIGINT, 143 for SIGTERM), ``where``
    (``"in stage 2/3 (w=1e+04)"``, ...), ``iterations`` (FDDP iterations done over all stages),
    ``stages`` (the ``StageInfo`` of the stages done, the interrupted one last, its reason
    ``"interrupted"``), ``xs`` ``(N+1, 2n)`` and ``us`` ``(N, m)``: FDDP's last accepted iterate, the
    best it found (None when the solve had not started).
    """

    def __init__(
        self,
        signal: str,
        where: str,
        iterations: int = 0,
        stages: Sequence[Any] = (),
        xs: np.ndarray | None = None,
        us: np.ndarray | None = None,
    ):
        self.signal, self.where, self.iterations, self.stages, self.xs, self.us = (
            signal,
            where,
            iterations,
            tuple(stages),
            xs,
            us,
        )
        self.exit_code = 143 if signal == "SIGTERM" else 130
        super().__init__(f"interrupted by {signal} {where} after {iterations} FDDP iterations")


class Interrupts:
    """While active (in the main thread), SIGINT and SIGTERM only record their name (``received``,
    the first one) instead of stopping the process.

    The idea of ``search.stop.Signals``, with one difference: a second signal is recorded too, not
    given the default behaviour. FDDP runs in C++ and calls back into Python (the callbacks, the
    actuation and residual models); an exception raised there, as the default SIGINT handler's
    ``KeyboardInterrupt``, cannot pass through C++ and aborts the process (SIGABRT). A recorded
    signal ends the solve after at most one more iteration (``_solve_stage``).

    An outer handler that records signals too (``underactuated polish`` records them from its
    start) marks itself with a ``pending`` list of the signal names it received: a signal it holds
    counts here from the start, and one received here is handed back to it at the end.
    """

    def __init__(self) -> None:
        self.received: str | None = None
        self._old: dict[int, Any] = {}

    def _handle(self, signum: int, frame: Any) -> None:
        if self.received is None:
            self.received = signal.Signals(signum).name

    def _outer(self) -> list[str] | None:
        outer = [getattr(old, "pending", None) for old in self._old.values()]
        return next((p for p in outer if isinstance(p, list)), None)

    def __enter__(self) -> Interrupts:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
            outer = self._outer()
            if outer and self.received is None:  # a signal before this block: it counts from the start
                self.received = outer[0]
        return self

    def __exit__(self, *exc: object) -> None:
        outer = self._outer()
        if outer is not None and not outer and self.received is not None:
            outer.append(self.received)  # (the outer recorder learns of it too)
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()
