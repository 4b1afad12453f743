"""Objectives of a switching sequence, batched over a population.

- State cost, eq. (9): E = Σ_{i=1..N} e_iᵀ W e_i with e_i = x_i − x_goal, x = [q; v].
- Optional terminal term: ``terminal_weight`` · e_Nᵀ W e_N (0 = the paper's objective).
- Obstacles, eq. (10): d = min over samples i = 0..N, links and obstacles of the signed
  distance (negative inside), from coal.
- Tracking, eq. (11): δ = max over samples of the tip's distance to the desired path.

Constraint handling (``constraint``):

- ``"feasibility"`` (default): constraints d ≥ margin and δ ≤ ε go to pymoo as inequality
  constraints; its GA ranks by constraint violation first, so every feasible sequence ranks
  ahead of every infeasible one, and among feasible ones by E. This is what keeps the arm clear:
  at the paper's weights E ≈ 1e6–1e7 while λ|d| is a few hundred, so a penalty that small
  cannot.
- ``"penalty"``: the paper's penalties exactly, eq. (12) with its sign corrected (ERRATA):
  E + λ|d| if d ≤ 0, and eq. (13): E + λ₁|δ| if |δ| > ε.

Option ``final_tolerance`` (rad): the constraint max_j |q_j(T) − q_j,goal| ≤ tolerance, in both
modes. The paper's E sums over all samples and is dominated by the first seconds, so it does not
by itself make the arm end at the goal; this makes the end state a requirement.

In both modes a diverged or singular rollout is infeasible (a constraint violation of 1 + …),
never NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CONSTRAINTS = ("feasibility", "penalty")
#: Scalar fitness of infeasible sequences is INFEASIBLE · (1 + violation): above any feasible one.
INFEASIBLE = 1e20


@dataclass(frozen=True)
class Evaluation:
    """Scores of a population ``(B,)`` each.

    Attributes:
        E: state cost (9).
        terminal: e_Nᵀ W e_N (unweighted by ``terminal_weight``).
        clearance: min signed link–obstacle distance over samples, m (inf without obstacles).
        deviation: max tip–path distance over samples, m (0 without a path).
        final_error: max_j |q_j(T) − q_j,goal|, rad.
        failed: diverged or singular rollout.
        diverged: diverged rollout.
        objective: the optimised objective F (E + terminal term [+ penalties]).
        G: constraint values ``(B, c)`` (≤ 0 is satisfied).
        violation: total violation Σ max(G, 0) ``(B,)``.
        fitness: scalar ranking key: F if feasible else INFEASIBLE · (1 + violation).
    """

    E: np.ndarray
    terminal: np.ndarray
    clearance: np.ndarray
    deviation: np.ndarray
    final_error: np.ndarray
    failed: np.ndarray
    diverged: np.ndarray
    objective: np.ndarray
    G: np.ndarray
    violation: np.ndarray
    fitness: np.ndarray

    @property
    def feasible(self) -> np.ndarray:
        return self.violation <= 0


def state_cost(q: np.ndarray, v: np.ndarray, goal: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(E, terminal) for trajectories ``q, v (B, N+1, n)``; samples 1..N for E."""
    n = q.shape[-1]
    eq = q[:, 1:] - goal[:n]
    ev = v[:, 1:] - goal[n:]
    per_sample = eq**2 @ weights[:n] + ev**2 @ weights[n:]
    return per_sample.sum(axis=1), per_sample[:, -1]


def combine(
    E: np.ndarray,
    terminal: np.ndarray,
    clearance: np.ndarray,
    deviation: np.ndarray,
    final_error: np.ndarray,
    failed: np.ndarray,
    diverged: np.ndarray,
    *,
    constraint: str,
    terminal_weight: float,
    has_obstacles: bool,
    has_path: bool,
    penalty: float,
    path_penalty: float,
    path_tolerance: float,
    clearance_margin: float,
    final_tolerance: float | None = None,
) -> Evaluation:
    """Objective, constraints and scalar fitness from the raw scores (module doc)."""
    F = E + terminal_weight * terminal
    cols = [np.where(failed, 1.0, 0.0)]
    if constraint == "feasibility":
        if has_obstacles:
            cols.append(clearance_margin - clearance)
        if has_path:
            cols.append(deviation - path_tolerance)
    else:
        if has_obstacles:
            F = F + np.where(clearance <= 0, penalty * np.abs(clearance), 0.0)
        if has_path:
            F = F + np.where(np.abs(deviation) > path_tolerance, path_penalty * np.abs(deviation), 0.0)
    if final_tolerance is not None:  # an option in both modes: final error <= tolerance
        cols.append(final_error - final_tolerance)
    G = np.stack(cols, axis=1)
    G[failed, 1:] = np.maximum(G[failed, 1:], 0.0)  # a failed rollout's partial scores still count
    F = np.where(np.isfinite(F), F, INFEASIBLE)
    violation = np.maximum(G, 0.0).sum(axis=1)
    fitness = np.where(violation > 0, INFEASIBLE * (1.0 + violation), F)
    return Evaluation(E, terminal, clearance, deviation, final_error, failed, diverged, F, G, violation, fitness)
