"""What the views read of a run: ``RunLike`` (a run: ``results.Result`` is one) and
``GenerationLike`` (a line of its history: ``results.Generation`` is one).

The views (``viz`` and ``viz.plots``) type what they draw by these protocols and never import
``results``: the run record imports the views (to draw a run's figures and page), never the
other way round. Each protocol names only the attributes a view reads, read-only.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import numpy as np

    from ..scenario import Scenario
    from ..sim.simulate import Trajectory


class GenerationLike(Protocol):
    """One line of a search history, as ``plots.plot_history`` draws it."""

    @property
    def generation(self) -> int: ...

    @property
    def best_objective(self) -> float: ...

    @property
    def best_violation(self) -> float: ...

    @property
    def feasible_fraction(self) -> float: ...

    @property
    def stage(self) -> str: ...


class RunLike(Protocol):
    """A run as the views read it: its scenario (arm, obstacles, path, PSCs, goal), seed, genes,
    metrics (``result.json["metrics"]``), trajectory and search history."""

    @property
    def scenario(self) -> Scenario: ...

    @property
    def seed(self) -> int: ...

    @property
    def genes(self) -> np.ndarray: ...

    @property
    def metrics(self) -> Mapping[str, Any]: ...

    @property
    def trajectory(self) -> Trajectory: ...

    @property
    def history(self) -> Sequence[GenerationLike]: ...
