"""Typed errors. Each names the bad value and what is allowed."""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from pathlib import Path
from typing import Any


class UnderactuatedError(ValueError):
    """Base class of every error the toolkit raises on bad input."""


class SpecError(UnderactuatedError):
    """An arm specification value is out of range or inconsistent."""


class URDFError(UnderactuatedError):
    """A URDF does not parse, or is not the kind of model that is needed."""


class PassiveJointError(SpecError):
    """The declared passive joints are unknown, duplicated or leave no valid split."""


class ResourceNotFound(UnderactuatedError, FileNotFoundError):
    """A robot or scenario file was not found; the message lists every place looked at."""

    def __init__(self, what: str, places: Iterable[str]):
        self.places = list(places)
        lines = "\n  ".join(self.places) or "(no places configured)"
        super().__init__(f"{what} not found. Looked in:\n  {lines}")


def close_matches(name: str, valid: Iterable[str]) -> list[str]:
    """The names of ``valid`` close to a mistyped ``name`` (``difflib``; at most 3, closest first)."""
    return difflib.get_close_matches(str(name), [str(v) for v in valid], n=3, cutoff=0.6)


def did_you_mean(names: str | Iterable[str], valid: Iterable[str]) -> str:
    """``"; did you mean 'generations'?"`` for a mistyped name (or a list of one), ``"; did you mean
    'generations' for 'generation', 'segments' for 'segment'?"`` for several, ``""`` when nothing is close."""
    pool, wanted = list(valid), [names] if isinstance(names, str) else list(names)
    found = [(n, close_matches(n, pool)) for n in wanted]
    parts = [
        " or ".join(repr(m) for m in near) + ("" if len(wanted) == 1 else f" for {n!r}") for n, near in found if near
    ]
    return f"; did you mean {', '.join(parts)}?" if parts else ""


class UnknownName(UnderactuatedError, KeyError):
    """A name (robot, scenario, setting) is not one of the valid names; the message ends with the
    close ones (``suggestions``), if any."""

    def __init__(self, kind: str, name: str, valid: Iterable[str]):
        self.kind, self.name, self.valid = kind, name, sorted(valid)
        self.suggestions = close_matches(name, self.valid)
        super().__init__(f"unknown {kind} {name!r}; valid: {', '.join(self.valid)}{did_you_mean(name, self.valid)}")

    def __str__(self) -> str:  # KeyError would quote the message
        return self.args[0]


class SimulationError(UnderactuatedError):
    """Bad simulation input: shapes, gains, genes, time grid or states."""


class ScenarioError(UnderactuatedError):
    """A scenario file or override is invalid."""


class EngineMismatch(UnderactuatedError):
    """Two engines disagree on the same rollout beyond the allowed tolerance.

    ``result`` holds the run whose cross-check failed (``search.optimize``), so that finished
    work can still be saved and inspected.
    """

    def __init__(self, message: str, result: Any = None):
        self.result = result
        super().__init__(message)


class MissingDependency(UnderactuatedError, ImportError):
    """An optional dependency a call needs is not installed (an ``ImportError`` too, as the
    import's own error was); the message names the extra that installs it."""


class PolishUnavailable(UnderactuatedError, ImportError):
    """The optimal-control polish needs crocoddyl (the ``oc`` extra), missing here or installed
    with a Pinocchio it does not run with; the message gives the install command."""


class PolishError(UnderactuatedError):
    """Bad input to the optimal-control polish: a setting, the result, or a scenario setting it
    cannot express (named in the message)."""


class ViewerError(UnderactuatedError):
    """The viewer cannot start, lost its server, or was given something it cannot draw."""


class FastPathUnavailable(UnderactuatedError):
    """The compiled kernel cannot model this arm or scene; ``reason`` says why."""

    def __init__(self, reason: str):
        self.reason = reason
        super().__init__(f"compiled fast path unavailable: {reason}")


class RunInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped a search after a finished generation.

    A ``KeyboardInterrupt``, not an error: a caller's ``try: ... except Exception:`` (a loop over
    seeds, a notebook cell) does not swallow it, and the interrupt stops the caller too.

    Attributes: ``signal`` (its name), ``generation`` and ``generations`` (done, planned),
    ``checkpoint`` (the file written, or None without a checkpoint directory), ``exit_code``
    (130 for SIGINT, 143 for SIGTERM, as a shell reports them), ``resume`` (how to go on:
    ``optimize(scenario, seed, checkpoint_dir=..., resume=True)``, or None without a checkpoint).
    """

    def __init__(
        self, signal: str, generation: int, generations: int, checkpoint: object = None, stage: str | None = None
    ):
        # stage: where a later stage stopped ("in stage 2/4 (cmaes)", "after stage 3/4 (polish)")
        self.signal, self.generation, self.generations, self.checkpoint = signal, generation, generations, checkpoint
        self.stage = stage
        self.exit_code = 143 if signal == "SIGTERM" else 130
        self.resume = (
            None
            if checkpoint is None
            else (f"optimize(scenario, seed, checkpoint_dir={str(Path(str(checkpoint)).parent)!r}, resume=True)")
        )
        where = f"; checkpoint {checkpoint}" if checkpoint is not None else "; no checkpoint directory, nothing kept"
        when = f"after generation {generation}/{generations}" if stage is None else f"{stage}, the GA done"
        super().__init__(f"interrupted by {signal} {when}{where}")


class Terminated(KeyboardInterrupt):
    """SIGTERM of an ``underactuated`` command outside the commands' own handlers (``run``,
    ``polish`` and ``sweep`` install theirs): a ``KeyboardInterrupt``, so that every command stops
    the way Ctrl-C stops it; the CLI exits 143 with one line."""
