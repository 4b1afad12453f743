"""Progress of a search on stderr: a bar on a terminal or in Jupyter, plain log lines when piped."""

from __future__ import annotations

import logging
import sys
import time

from ..results import Generation

log = logging.getLogger("underactuated.search")  # the CLI shows its info lines


def in_jupyter() -> bool:
    """Whether this runs in a Jupyter kernel (its output shows a bar redrawn with ``\\r``)."""
    ipython = sys.modules.get("IPython")
    try:
        shell = ipython.get_ipython() if ipython is not None else None
    except Exception:  # noqa: BLE001 - any IPython oddity: not Jupyter
        return False
    return shell is not None and getattr(shell, "kernel", None) is not None


class Progress:
    """The GA's progress: a bar on a terminal (``enabled``: best, feasible fraction, rollouts/s,
    ETA), else a plain ``log.info`` line every tenth of the run or 30 s (piped, batch jobs)."""

    def __init__(self, total: int, enabled: bool, first: int = 0, rollouts: int = 0):
        self.total, self.enabled, self.start = total, enabled, time.perf_counter()
        self.first, self.rollouts0, self.said = first, rollouts, time.perf_counter()

    def text(self, line: Generation, rollouts: int) -> str:
        took = time.perf_counter() - self.start
        done = max(line.generation - self.first, 1)
        eta = took / done * (self.total - line.generation)
        rate = (rollouts - self.rollouts0) / took if took > 0 else 0.0
        state = f"best {line.best_objective:.4g}" + (
            "" if line.best_violation <= 0 else f" (infeasible, cv {line.best_violation:.3g})"
        )
        return (
            f"{line.generation}/{self.total} gen  {state}  feasible {line.feasible_fraction:.0%}  "
            f"{rate:,.0f} rollouts/s  {took:.0f}s, ETA {eta:.0f}s"
        )

    def update(self, line: Generation, rollouts: int) -> None:
        if self.enabled:
            bar = "#" * int(30 * line.generation / self.total)
            sys.stderr.write(f"\r[{bar:<30}] {self.text(line, rollouts)} ")
            sys.stderr.flush()
            return
        step = max(1, self.total // 10)
        if line.generation % step == 0 or line.generation == self.total or time.perf_counter() - self.said > 30:
            self.said = time.perf_counter()
            log.info("GA %s", self.text(line, rollouts))

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
