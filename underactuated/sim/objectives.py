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
- ``"penalty"``: the paper's penalties exactly, eq. (12) with its sign corrected (docs/errata.md):
  E + λ|d| if d ≤ 0, and eq. (13): E + λ₁|δ| if |δ| > ε.

Option ``limits`` (a scenario's joint position and velocity limits, ``task.JointLimits``): the
constraint max over samples and joints of max(q − upper, lower − q, |q̇| − velocity) ≤ 0 (rad and
rad/s), in both modes (the paper has no penalty for it: a limit is the robot's, not a trade-off).

Option ``final_tolerance`` (rad): the constraint max_j |q_j(T) − q_j,goal| ≤ tolerance, in both
modes. The paper's E sums over all samples and is dominated by the first seconds, so it does not
by itself make the arm end at the goal; this makes the end state a requirement.

In both modes a diverged or singular rollout is infeasible (a constraint violation of 1 + …),
never NaN.

The scoring contract: every engine (``engines``) turns a population of genes into ``RawScores``;
``ObjectiveSettings`` holds what the scenario says about combining them; ``evaluate(raw,
settings)`` is the one function that makes objective, constraints and fitness (``Evaluation``).
Nothing else combines scores.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields

import numpy as np

from .._repr import batch_repr
from ..exceptions import ScenarioError

CONSTRAINTS = ("feasibility", "penalty")
#: Scalar fitness of infeasible sequences is INFEASIBLE · (1 + violation): above any feasible one.
INFEASIBLE = 1e20


@dataclass(frozen=True, eq=False)
class RawScores:
    """What an engine measures for a population of B rollouts (``(B,)`` each unless noted).

    Attributes:
        E: state cost (9) over samples 1..N.
        terminal: e_Nᵀ W e_N (unweighted by ``terminal_weight``).
        clearance: min signed link–obstacle distance over samples 0..N, m (inf without obstacles).
        deviation: max tip–path distance over samples 0..N, m (0 without a path).
        final_error: max_j |q_j(T) − q_j,goal|, rad.
        final_q, final_v: the state at T ``(B, n)``, rad and rad/s (the last valid state of a
            stopped rollout).
        diverged: the state blew up and the rollout stopped.
        singular: a singular step under the ``"infeasible"`` policy stopped the rollout.
        stop: index of the last valid sample (N if the rollout ran to T).
        singular_events: RK4 stages where M[P,U] was ill-conditioned.
        saturated_events: RK4 stages where a torque limit clipped τ.
        limit_position, limit_velocity: the largest violation of the task's joint position
            limits (rad) and velocity limits (rad/s) over samples 0..N and joints, 0 when within;
            None when the task has no limits (or the engine does not model them).
    """

    E: np.ndarray
    terminal: np.ndarray
    clearance: np.ndarray
    deviation: np.ndarray
    final_error: np.ndarray
    final_q: np.ndarray
    final_v: np.ndarray
    diverged: np.ndarray
    singular: np.ndarray
    stop: np.ndarray
    singular_events: np.ndarray
    saturated_events: np.ndarray
    limit_position: np.ndarray | None = field(default=None, repr=False)
    limit_velocity: np.ndarray | None = field(default=None, repr=False)

    def __repr__(self) -> str:
        return batch_repr(self)

    @property
    def limit_violation(self) -> np.ndarray | None:
        """max(``limit_position``, ``limit_velocity``) ``(B,)`` (rad or rad/s), or None."""
        if self.limit_position is None or self.limit_velocity is None:
            return None
        return np.maximum(self.limit_position, self.limit_velocity)

    @property
    def failed(self) -> np.ndarray:
        """Diverged or singular ``(B,)``: infeasible whatever the constraint handling."""
        return self.diverged | self.singular

    @property
    def final_velocity(self) -> np.ndarray:
        """‖q̇(T)‖ ``(B,)``, rad/s."""
        return np.linalg.norm(self.final_v, axis=1)

    def __len__(self) -> int:
        return int(self.E.shape[0])

    def take(self, rows: np.ndarray | list[int] | slice) -> RawScores:
        """The scores of some rows, as a new ``RawScores``."""
        out = {f.name: None if getattr(self, f.name) is None else getattr(self, f.name)[rows] for f in fields(self)}
        return RawScores(**out)  # type: ignore[arg-type]  # (None only where the field allows it)

    @staticmethod
    def concatenate(parts: list[RawScores]) -> RawScores:
        """Rows of several ``RawScores`` in order (a field None in every part stays None; in some
        parts only, it counts as 0 there)."""
        out: dict[str, np.ndarray | None] = {}
        for f in fields(RawScores):
            values = [getattr(p, f.name) for p in parts]
            if all(v is None for v in values):
                out[f.name] = None
                continue
            out[f.name] = np.concatenate([np.zeros(len(p)) if v is None else v for p, v in zip(parts, values)])
        return RawScores(**out)  # type: ignore[arg-type]


@dataclass(frozen=True)
class ObjectiveSettings:
    """How raw scores become objective, constraints and fitness (module doc).

    Attributes:
        constraint: ``"feasibility"`` (default) or ``"penalty"`` (the paper's, eq. 12–13).
        terminal_weight: weight of e_Nᵀ W e_N added to E (0: the paper's objective).
        has_obstacles, has_path: whether clearance and deviation are part of the task.
        penalty: λ of eq. (12); path_penalty: λ₁ of eq. (13).
        path_tolerance: ε, m; clearance_margin: required clearance, m (feasibility mode).
        final_tolerance: max |q(T) − q_goal| allowed, rad, in both modes (None: no such constraint).
        rest_tolerance: max |q̇(T)| allowed, rad/s, in both modes (None: no such constraint).
        has_limits: whether the task's joint position and velocity limits are a constraint (both
            modes; the raw scores must then carry ``limit_position`` and ``limit_velocity``).
        cost_terms: callables ``term(raw: RawScores) -> (B,)`` whose values are added to the
            objective (a scenario's ``cost_terms``, ``"module:function"`` references).
    """

    constraint: str = "feasibility"
    terminal_weight: float = 0.0
    has_obstacles: bool = False
    has_path: bool = False
    penalty: float = 4000.0
    path_penalty: float = 800.0
    path_tolerance: float = 0.019
    clearance_margin: float = 0.0
    final_tolerance: float | None = None
    rest_tolerance: float | None = None
    has_limits: bool = False
    cost_terms: tuple[Callable[[RawScores], np.ndarray], ...] = ()

    def __post_init__(self) -> None:
        if self.constraint not in CONSTRAINTS:
            raise ScenarioError(f"constraint = {self.constraint!r}; allowed: {', '.join(CONSTRAINTS)}")

    @property
    def columns(self) -> tuple[str, ...]:
        """Names of the constraint columns of ``Evaluation.G``, in order (G ≤ 0 is satisfied)."""
        cols = ["failed"]
        if self.constraint == "feasibility":
            cols += ["clearance"] * self.has_obstacles + ["deviation"] * self.has_path
        if self.has_limits:
            cols.append("limits")
        if self.final_tolerance is not None:
            cols.append("final_error")
        if self.rest_tolerance is not None:
            cols.append("final_velocity")
        return tuple(cols)

    @property
    def n_constraints(self) -> int:
        """Number of constraint columns (the pymoo problem's ``n_ieq_constr``)."""
        return len(self.columns)

    @staticmethod
    def infeasible_fitness(violation: np.ndarray | float) -> np.ndarray | float:
        """Scalar fitness of an infeasible sequence: INFEASIBLE · (1 + violation)."""
        return INFEASIBLE * (1.0 + violation)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Scores of a population ``(B,)`` each: the raw scores and what ``evaluate`` made of them.

    Attributes:
        raw: the engine's ``RawScores``.
        objective: the optimised objective F (E + terminal term [+ penalties]).
        G: constraint values ``(B, c)`` (≤ 0 is satisfied; columns ``ObjectiveSettings.columns``).
        violation: total violation Σ max(G, 0) ``(B,)``.
        fitness: scalar ranking key: F if feasible else INFEASIBLE · (1 + violation).
    """

    raw: RawScores
    objective: np.ndarray
    G: np.ndarray
    violation: np.ndarray
    fitness: np.ndarray

    def __repr__(self) -> str:
        return batch_repr(self)

    @property
    def feasible(self) -> np.ndarray:
        return self.violation <= 0

    # the raw scores, read through (E, clearance, ... of the population)
    E = property(lambda self: self.raw.E, doc="state cost (9) ``(B,)``")
    terminal = property(lambda self: self.raw.terminal, doc="e_Nᵀ W e_N ``(B,)``")
    clearance = property(lambda self: self.raw.clearance, doc="min signed clearance ``(B,)``, m")
    deviation = property(lambda self: self.raw.deviation, doc="max path deviation ``(B,)``, m")
    final_error = property(lambda self: self.raw.final_error, doc="max |q(T) − q_goal| ``(B,)``, rad")
    failed = property(lambda self: self.raw.failed, doc="diverged or singular ``(B,)``")
    diverged = property(lambda self: self.raw.diverged, doc="diverged ``(B,)``")


def state_cost(q: np.ndarray, v: np.ndarray, goal: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(E, terminal) for trajectories ``q, v (B, N+1, n)``; samples 1..N for E."""
    n = q.shape[-1]
    eq = q[:, 1:] - goal[:n]
    ev = v[:, 1:] - goal[n:]
    with np.errstate(over="ignore", invalid="ignore"):  # extreme weights: E = inf, handled by evaluate
        per_sample = eq**2 @ weights[:n] + ev**2 @ weights[n:]
    return per_sample.sum(axis=1), per_sample[:, -1]


def evaluate(raw: RawScores, settings: ObjectiveSettings) -> Evaluation:
    """Objective, constraints and scalar fitness of ``raw`` under ``settings`` (module doc)."""
    with np.errstate(over="ignore", invalid="ignore"):  # extreme settings: inf is handled below
        return _evaluate(raw, settings)


def _evaluate(raw: RawScores, settings: ObjectiveSettings) -> Evaluation:
    s = settings
    failed = raw.failed
    limits = raw.limit_violation
    if s.has_limits and limits is None:
        raise ScenarioError(
            "the scenario enforces joint limits (limits) but these raw scores do not measure them: score with "
            "the Pinocchio reference engine (the compiled kernel does not model joint limits)"
        )
    F = raw.E + s.terminal_weight * raw.terminal
    for term in s.cost_terms:  # the user's terms, (B,) each
        value = _term_value(term, raw)
        if value.shape != F.shape:
            raise ScenarioError(
                f"cost term {getattr(term, '__name__', term)!r} returned shape {value.shape}; "
                f"it must return one number per row {F.shape}"
            )
        F = F + value
    if s.constraint == "penalty":
        if s.has_obstacles:
            F = F + np.where(raw.clearance <= 0, s.penalty * np.abs(raw.clearance), 0.0)
        if s.has_path:
            F = F + np.where(np.abs(raw.deviation) > s.path_tolerance, s.path_penalty * np.abs(raw.deviation), 0.0)
    column = {  # each constraint of ObjectiveSettings.columns, G <= 0 when satisfied
        "failed": lambda: np.where(failed, 1.0, 0.0),
        "clearance": lambda: s.clearance_margin - raw.clearance,
        "deviation": lambda: raw.deviation - s.path_tolerance,
        "limits": lambda: limits,  # rad or rad/s beyond the joint limits, in both modes
        "final_error": lambda: raw.final_error - s.final_tolerance,  # an option in both modes
        "final_velocity": lambda: np.abs(raw.final_v).max(axis=1, initial=0.0) - s.rest_tolerance,  # at rest
    }
    G = np.stack([column[name]() for name in s.columns], axis=1)
    G[failed, 1:] = np.maximum(G[failed, 1:], 0.0)  # a failed rollout's partial scores still count
    F = np.where(np.isfinite(F), F, INFEASIBLE)
    violation = np.maximum(G, 0.0).sum(axis=1)
    fitness = np.where(violation > 0, np.minimum(s.infeasible_fitness(violation), np.finfo(float).max), F)
    return Evaluation(raw, F, G, violation, fitness)


def _term_value(term: Callable[[RawScores], np.ndarray], raw: RawScores) -> np.ndarray:
    """``term(raw)`` as floats; an exception of the user's term, or its ``sys.exit``, as a one-line
    ``ScenarioError`` naming the term (``module:function``) and what it raised."""
    name = f"{getattr(term, '__module__', None) or '?'}:{getattr(term, '__qualname__', None) or repr(term)}"
    try:
        value = term(raw)
    except SystemExit as exc:  # not a silent exit of the whole process from inside the scoring
        raise ScenarioError(
            f"cost term {name} called sys.exit({exc.code!r}) while scoring; a cost term must return one number per "
            "row (raise an error to stop)"
        ) from None
    except Exception as exc:
        reason = " ".join(str(exc).split())[:300]
        raise ScenarioError(
            f"cost term {name} raised {type(exc).__name__}{': ' + reason if reason else ''}; fix the term "
            "(it gets the RawScores of a batch and returns one number per row)"
        ) from exc
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(
            f"cost term {name} returned {type(value).__name__} {value!r:.60}, not numbers; it must return one "
            "number per row"
        ) from exc
