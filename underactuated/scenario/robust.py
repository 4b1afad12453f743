"""The ``[search.robust]`` table: score every candidate on plants drawn around the model.

``samples`` plants are drawn once per search (seed ``seed``; the same draws for every candidate
of every generation, so candidates compare on common plants), each changing one model parameter
of double_pendulum's model category (``robustness.categories.model_parameters``: a link's m c,
m, I about its axis, damping, Coulomb friction, or the motor inertia) to a level drawn uniformly
from that category's range. A candidate's E, terminal cost, final error, clearance and path
deviation are then its ``measure`` over those plants: ``"mean"``, ``"cvar"`` (the mean of the worst
``cvar_fraction`` of them) or ``"worst"``; the search minimises that (``robustness.robust``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..exceptions import ScenarioError

__all__ = ["ROBUST_KEYS", "ROBUST_MEASURES", "ROBUST_SAMPLES_MAX", "RobustSettings", "robust_settings"]

#: The measures of a candidate over the drawn plants.
ROBUST_MEASURES = ("mean", "cvar", "worst")
#: Most plants per candidate (each multiplies the search's work).
ROBUST_SAMPLES_MAX = 256


@dataclass(frozen=True)
class RobustSettings:
    """``[search.robust]`` (module doc).

    Attributes:
        samples: plants per candidate, 1..``ROBUST_SAMPLES_MAX``.
        measure: one of ``ROBUST_MEASURES``.
        cvar_fraction: the worst share of the plants ``"cvar"`` averages, in (0, 1].
        seed: seed of the draws.
    """

    samples: int = 8
    measure: str = "mean"
    cvar_fraction: float = 0.25
    seed: int = 0

    def __post_init__(self) -> None:
        s = self.samples
        if isinstance(s, bool) or not isinstance(s, int) or not 1 <= s <= ROBUST_SAMPLES_MAX:
            raise ScenarioError(f"search.robust.samples = {s!r}: a whole number in 1..{ROBUST_SAMPLES_MAX}")
        if self.measure not in ROBUST_MEASURES:
            raise ScenarioError(f"search.robust.measure = {self.measure!r}; allowed: {', '.join(ROBUST_MEASURES)}")
        f = self.cvar_fraction
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not (math.isfinite(f) and 0 < f <= 1):
            raise ScenarioError(f"search.robust.cvar_fraction = {f!r}: a number in (0, 1]")
        object.__setattr__(self, "cvar_fraction", float(f))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ScenarioError(f"search.robust.seed = {self.seed!r}: a whole number >= 0")

    def to_dict(self) -> dict[str, Any]:
        return {
            "samples": self.samples,
            "measure": self.measure,
            "cvar_fraction": self.cvar_fraction,
            "seed": self.seed,
        }


ROBUST_KEYS = tuple(RobustSettings.__dataclass_fields__)


def robust_settings(value: Any) -> RobustSettings | None:
    """``search.robust`` as ``RobustSettings`` (None stays None); unknown keys are refused."""
    if value is None or isinstance(value, RobustSettings):
        return value
    if not isinstance(value, Mapping):
        raise ScenarioError(f'search.robust = {value!r}: a table such as {{samples = 8, measure = "cvar"}}')
    unknown = sorted(set(value) - set(ROBUST_KEYS))
    if unknown:
        raise ScenarioError(f"unknown [search.robust] keys {unknown}; allowed: {list(ROBUST_KEYS)}")
    return RobustSettings(**value)
