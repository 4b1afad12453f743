"""The robustness scores, as double_pendulum's benchmark computes them, and the success test.

Per category (``categories.CATEGORIES``):

* ``model``, ``u_responsiveness``, ``delay``, ``perturbation``: successes / runs;
* ``measurement_noise``, ``u_noise``: a level passes if the mean success over its reps is > 0.5
  (exactly half does not pass); the score is passing levels / levels.

The overall score is the mean of the category scores present.

The success test of one run (``success``): not diverged; max over joints of |wrap(q_N − q*)| <
``final_tolerance`` and max |v_N| < ``rest_tolerance`` (wrap into [−π, π)); with obstacles, the
minimum clearance over the run > 0; with a path, the maximum path deviation <= ``path_tolerance``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..control.hold import wrap
from ..exceptions import SimulationError
from .categories import CATEGORIES

__all__ = ["LEVEL_PASS", "NOISE_CATEGORIES", "category_score", "overall", "scores", "success"]

#: The categories scored by level (mean success over the reps > ``LEVEL_PASS``).
NOISE_CATEGORIES = ("measurement_noise", "u_noise")
#: A noise level passes if its mean success is strictly above this.
LEVEL_PASS = 0.5


def category_score(category: str, levels: ArrayLike, success: ArrayLike) -> float:
    """The score in [0, 1] of one category from its runs' level indices ``(R,)`` and successes
    ``(R,)`` bool (module doc); ``SimulationError`` for an unknown category or no runs."""
    if category not in CATEGORIES:
        raise SimulationError(f"category {category!r}: choose one of {', '.join(CATEGORIES)}")
    lv = np.asarray(levels).reshape(-1)
    ok = np.asarray(success, dtype=bool).reshape(-1)
    if lv.shape != ok.shape or ok.size == 0:
        raise SimulationError(f"{category}: {lv.size} levels for {ok.size} successes; give one of each per run, >= 1")
    if category in NOISE_CATEGORIES:
        passed = [float(np.mean(ok[lv == level])) > LEVEL_PASS for level in np.unique(lv)]
        return float(np.sum(passed)) / len(passed)
    return float(np.sum(ok)) / ok.size


def scores(categories: Sequence[str], levels: ArrayLike, success: ArrayLike) -> dict[str, float]:
    """The score of every category present in ``categories (R,)`` (names per run), in
    ``CATEGORIES`` order, from the runs' ``levels (R,)`` and ``success (R,)``."""
    cat = np.asarray(list(categories), dtype=object)
    lv, ok = np.asarray(levels), np.asarray(success, dtype=bool)
    if not (cat.shape == lv.shape == ok.shape):
        raise SimulationError(f"{cat.size} categories, {lv.size} levels, {ok.size} successes: give one each per run")
    return {c: category_score(c, lv[cat == c], ok[cat == c]) for c in CATEGORIES if np.any(cat == c)}


def overall(category_scores: dict[str, float]) -> float:
    """The mean of the category scores (``SimulationError`` if there are none)."""
    if not category_scores:
        raise SimulationError("no category scores: the overall score is the mean of at least one")
    return float(np.mean(list(category_scores.values())))


def success(
    final: np.ndarray,
    goal: np.ndarray,
    diverged: np.ndarray,
    *,
    final_tolerance: float,
    rest_tolerance: float,
    clearance: np.ndarray | None = None,
    deviation: np.ndarray | None = None,
    path_tolerance: float | None = None,
) -> np.ndarray:
    """Which runs succeed ``(R,)`` bool (module doc): final states ``final (R, 2n)`` [q; v] rad,
    rad/s, ``goal (2n,)`` (its q used), ``diverged (R,)``; ``clearance (R,)`` m when the scene has
    obstacles (None: not tested); ``deviation (R,)`` m with ``path_tolerance`` m when the task has
    a path (None: not tested)."""
    X = np.asarray(final, dtype=float)
    if X.ndim != 2 or X.shape[1] % 2:
        raise SimulationError(f"final must be (R, 2n) states, got shape {X.shape}")
    n = X.shape[1] // 2
    g = np.asarray(goal, dtype=float).reshape(-1)
    if g.shape != (2 * n,):
        raise SimulationError(f"goal must be (2n,) = ({2 * n},), got shape {g.shape}")
    for name, tol in (("final_tolerance", final_tolerance), ("rest_tolerance", rest_tolerance)):
        if not (np.isfinite(tol) and tol > 0):
            raise SimulationError(f"{name} = {tol!r}: must be a finite number > 0")
    with np.errstate(invalid="ignore"):
        err = np.abs(wrap(X[:, :n] - g[:n])).max(axis=1)
        rest = np.abs(X[:, n:]).max(axis=1)
        ok = ~np.asarray(diverged, dtype=bool) & (err < final_tolerance) & (rest < rest_tolerance)
        if clearance is not None:
            ok &= np.asarray(clearance, dtype=float) > 0
        if deviation is not None:
            if path_tolerance is None:
                raise SimulationError("a path deviation was given without its path_tolerance (m)")
            ok &= np.asarray(deviation, dtype=float) <= path_tolerance
    return ok
