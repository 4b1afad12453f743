"""Typed errors. Each names the bad value and what is allowed."""

from __future__ import annotations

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


class UnknownName(UnderactuatedError, KeyError):
    """A name (robot, scenario, setting) is not one of the valid names."""

    def __init__(self, kind: str, name: str, valid: Iterable[str]):
        self.kind, self.name, self.valid = kind, name, sorted(valid)
        super().__init__(f"unknown {kind} {name!r}; valid: {', '.join(self.valid)}")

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
