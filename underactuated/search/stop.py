"""What ends a search early, as objects combined in one place (``StopRules``), and the signals.

- ``CallbackRule``: the caller's ``callback(line)`` returned True or raised ``StopSearch``
  (``"callback"``); it sees every line, the GA's and the later stages'.
- ``TimeLimit``: the search's time, resumed time included, reached a limit (``"time_limit"``).
- ``Stagnation``: the GA's best fitness has not improved for a number of generations
  (``"stagnation"``; the GA only: the later stages still run).
- The budget itself, the GA's generations, is pymoo's termination; each later stage has its own.
- ``Signals``: SIGINT and SIGTERM are recorded instead of stopping the process; the search then
  writes a checkpoint and raises ``RunInterrupted`` (an interrupt, not a stop rule).

Rules are asked in that order; the first that answers names why the search stopped
(``metrics["stopped"]``).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..exceptions import UnderactuatedError
from ..results import Generation


class StopSearch(Exception):  # noqa: N818 - a request, not an error
    """Raised by an ``optimize`` callback to end the search with the best so far as the result."""


def asks_to_stop(callback: Callable[[Generation], Any], line: Generation) -> bool:
    """Whether ``callback(line)`` asks to stop (returns True, or raises ``StopSearch``)."""
    try:
        return bool(isinstance(answer := callback(line), (bool, np.bool_)) and answer)
    except StopSearch:
        return True


class CallbackRule:
    """The caller's callback: called with every line; once it asks, the search stops."""

    name = "callback"

    def __init__(self, callback: Callable[[Generation], Any]):
        self.callback, self.asked = callback, False

    def see(self, line: Generation) -> None:
        if asks_to_stop(self.callback, line):
            self.asked = True

    def reached(self, history: Sequence[Generation], elapsed: float, in_ga: bool) -> bool:
        return self.asked


class TimeLimit:
    """Seconds of search (resumed time included)."""

    name = "time_limit"

    def __init__(self, seconds: float):
        if not (isinstance(seconds, (int, float)) and seconds > 0):
            raise UnderactuatedError(f"time_limit = {seconds!r}: seconds > 0 (or None)")
        self.seconds = seconds

    def see(self, line: Generation) -> None:
        pass  # the clock, not the lines, decides

    def reached(self, history: Sequence[Generation], elapsed: float, in_ga: bool) -> bool:
        return elapsed >= self.seconds


class Stagnation:
    """The GA's best fitness has not improved over the last ``window`` generations."""

    name = "stagnation"

    def __init__(self, window: int):
        if not isinstance(window, int) or isinstance(window, bool) or window < 1:
            raise UnderactuatedError(f"stagnation = {window!r}: a number of generations >= 1 (or None)")
        self.window = window

    def see(self, line: Generation) -> None:
        pass  # the history decides

    def reached(self, history: Sequence[Generation], elapsed: float, in_ga: bool) -> bool:
        if not in_ga:
            return False
        ga = [h.best_fitness for h in history if h.stage == "ga"]
        return len(ga) > self.window and not min(ga[-self.window :]) < min(ga[: -self.window])


class StopRules:
    """The stop rules of one search, asked in order (module doc); each argument None is off."""

    def __init__(
        self,
        callback: Callable[[Generation], Any] | None = None,
        time_limit: float | None = None,
        stagnation: int | None = None,
    ):
        rules: list[CallbackRule | TimeLimit | Stagnation] = []
        if callback is not None:
            rules.append(CallbackRule(callback))
        if time_limit is not None:
            rules.append(TimeLimit(time_limit))
        if stagnation is not None:
            rules.append(Stagnation(stagnation))
        self.rules = tuple(rules)

    def see(self, line: Generation) -> None:
        """Show every rule a new line of the history (the callback is called here)."""
        for rule in self.rules:
            rule.see(line)

    def reason(self, history: Sequence[Generation], elapsed: float, in_ga: bool) -> str | None:
        """The name of the first rule reached, or None (``in_ga``: during the GA, where stagnation
        counts; between later stages it does not)."""
        for rule in self.rules:
            if rule.reached(history, elapsed, in_ga):
                return rule.name
        return None


class Signals:
    """While active (in the main thread), SIGINT and SIGTERM set ``received`` (the signal's name)
    instead of stopping the process; a second signal gets the default behaviour."""

    def __init__(self) -> None:
        self.received: str | None = None
        self._old: dict[int, Any] = {}

    def _handle(self, signum: int, frame: Any) -> None:
        self.received = signal.Signals(signum).name
        for sig, old in self._old.items():  # the next one stops at once
            signal.signal(sig, old)

    def __enter__(self) -> Signals:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
