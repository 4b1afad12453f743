"""Partly stable controllers (PSCs), generated from the active/passive split.

For n joints of which m are actuated (passive set P, actuated set A), a PSC is a set S of m
joints to regulate; there are C(n, m). With U the other n − m joints (docs/architecture.md, Contracts):

    q̈_S = q̈_S,d + K_v (q̇_S,d − q̇_S) + K_p (q_S,d − q_S)
    M[P,U] q̈_U = −h_P − M[P,S] q̈_S        (passive rows of M q̈ + h = τ with τ_P = 0)
    τ_A = M[A,:] q̈ + h_A,  τ_P = 0.

The regulated joints then obey ë + K_v ė + K_p e = 0 (e = q_d − q). The collocated PSC
(S = A) only needs M[P,P], a principal block of a positive definite matrix, so it always exists.
The others need M[P,U] well conditioned: a step is *singular* when
σ_min(M[P,U]) < ``singular_tol`` · σ_min(M[P,P]), i.e. when the PSC's passive-row solve is more
than 1/``singular_tol`` times worse conditioned than the collocated one (which never fails);
the measure is independent of the arm's scale. For the paper's arm, law 2 divides by
m32 = a3 + b3 cos q3, which vanishes at |q3| ≈ 2.30 rad: with the default 1e-2 it is singular
for |m32| < 0.01 · m33. Policy (``singular_policy``):

- ``"infeasible"`` (default): the rollout is flagged singular and stopped; the GA scores it as
  infeasible. The step itself uses the collocated PSC so that every number stays finite.
- ``"collocated"``: the step falls back to the collocated PSC and the rollout goes on.

Either way the number of singular steps is counted and reported.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._repr import record_repr
from ..exceptions import SimulationError
from ..robot.model import Arm

#: The paper's gains for its 3-link arm (section 4.1): [kp1 kp2 kp3], [kv1 kv2 kv3].
PAPER_KP = (4.0, 8.0, 14.0)
PAPER_KV = (2.0, 4.0, 2.0)
#: Defaults for any other arm: kp = 8 s⁻², kv = 4 s⁻¹ per joint (damping ratio ≈ 0.71).
DEFAULT_KP = 8.0
DEFAULT_KV = 4.0
SINGULAR_POLICIES = ("infeasible", "collocated")
#: Most PSCs a family may have (C(n, m) grows fast: C(20, 10) = 184,756).
MAX_PSCS = 10_000


@dataclass(frozen=True)
class PSC:
    """One partly stable controller.

    Attributes:
        index: position in the family (the gene value that selects it).
        regulated: S, the 0-based joints driven by the PD law.
        free: U, the other joints, whose accelerations follow from the passive rows.
        collocated: True if S is the actuated set.
        family: the ``PSCFamily`` it belongs to (its arm, gains and limits; set by
            ``partly_stable_controllers``).
    """

    index: int
    regulated: tuple[int, ...]
    free: tuple[int, ...]
    collocated: bool
    family: PSCFamily | None = field(default=None, repr=False, compare=False)

    def torque(self, q: ArrayLike, v: ArrayLike, goal: ArrayLike) -> np.ndarray:
        """The joint torque this PSC applies in state (q, v): ``PSCFamily.torques`` for one state.

        Args:
            q, v: joint positions and velocities ``(n,)`` (or a batch ``(B, n)``), rad, rad/s.
            goal: the goal ``(n,)`` positions, or ``(2n,)`` [q; v] as a scenario's ``goal``.

        Returns:
            τ ``(n,)`` (or ``(B, n)``), N m, zero on the passive joints.
        """
        if self.family is None:
            raise SimulationError(f"PSC {self.index} has no family: make it with partly_stable_controllers(arm)")
        return self.family.torques(self.index, q, v, goal)[0]

    def __str__(self) -> str:
        joints = ", ".join(f"q{i + 1}" for i in self.regulated)
        return f"PSC {self.index}: regulates {joints}" + (" (collocated)" if self.collocated else "")


@dataclass(frozen=True, eq=False)
class PSCFamily:
    """All C(n, m) PSCs of an arm with their gains; indexable like a tuple of ``PSC``.

    Attributes:
        arm: the arm.
        kp, kv: PD gains per joint (n,), s⁻² and s⁻¹ (entries of joints a PSC does not regulate
            are unused by it).
        controllers: the PSCs; index 0 is the collocated one.
        singular_tol: σ_min(M[P,U]) below this fraction of σ_min(M[P,P]) is singular (module doc).
        singular_policy: ``"infeasible"`` or ``"collocated"``.
        torque_limit: per-joint |τ| bound (n,), N m, applied to τ_A by saturation; None = off.
    """

    arm: Arm
    kp: np.ndarray
    kv: np.ndarray
    controllers: tuple[PSC, ...]
    singular_tol: float = 1e-2
    singular_policy: str = "infeasible"
    torque_limit: np.ndarray | None = None

    def __repr__(self) -> str:
        return record_repr(
            "PSCFamily",
            arm=self.arm.name,
            psc=len(self.controllers),
            kp=self.kp,
            kv=self.kv,
            singular_policy=self.singular_policy,
            torque_limit=self.torque_limit,
        )

    def __post_init__(self) -> None:  # each PSC knows its family (PSC.torque)
        object.__setattr__(self, "controllers", tuple(dataclasses.replace(c, family=self) for c in self.controllers))

    def __len__(self) -> int:
        return len(self.controllers)

    def __getitem__(self, i: int) -> PSC:
        return self.controllers[i]

    def __iter__(self) -> Iterator[PSC]:
        return iter(self.controllers)

    @property
    def regulated(self) -> np.ndarray:
        """Regulated-joint mask per PSC, ``(C, n)`` bool."""
        mask = np.zeros((len(self), self.arm.n), dtype=bool)
        for c in self.controllers:
            mask[c.index, list(c.regulated)] = True
        return mask

    def accelerations(
        self,
        index: np.ndarray,
        q: np.ndarray,
        v: np.ndarray,
        M_P: np.ndarray,
        h_P: np.ndarray,
        q_goal: np.ndarray,
        v_goal: np.ndarray | None = None,
        a_goal: np.ndarray | None = None,
        gains: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The PSC's q̈ for a batch of states, each with its own PSC.

        Args:
            index: PSC index per state ``(B,)`` int.
            q, v: joint positions and velocities ``(B, n)``, rad and rad/s.
            M_P: passive rows of the mass matrix ``(B, p, n)``, kg m².
            h_P: passive entries of h ``(B, p)``, N m.
            q_goal, v_goal, a_goal: desired state ``(n,)`` or ``(B, n)``; v and a default to 0.
            gains: per-state gains ``(kp, kv)``, each ``(B, C, n)`` (per PSC and joint; the PSC
                actually used, the collocated one after a singular fallback, gives them);
                default: the family's ``kp``, ``kv``.

        Returns:
            ``(qdd, singular)``: q̈ ``(B, n)`` in rad/s², and a ``(B,)`` bool mask of the states
            where M[P,U] was ill-conditioned and the collocated PSC was used instead.
        """
        B, n = q.shape
        err_q = q_goal - q
        err_v = (0.0 if v_goal is None else v_goal) - v
        if gains is None:  # one PD law for every PSC: computed once (this runs at every RK4 stage)
            pd_all = self.kp * err_q + self.kv * err_v
            if a_goal is not None:
                pd_all = pd_all + a_goal
            pd = lambda rows, c: pd_all[rows]  # noqa: E731
        else:  # the PD law of PSC c at ``rows`` (B', n), with the per-state gains
            err_q, err_v = np.broadcast_to(err_q, (B, n)), np.broadcast_to(err_v, (B, n))
            extra = None if a_goal is None else np.broadcast_to(a_goal, (B, n))

            def pd(rows: np.ndarray, c: int) -> np.ndarray:
                out = gains[0][rows, c] * err_q[rows] + gains[1][rows, c] * err_v[rows]
                return out if extra is None else out + extra[rows]

        qdd = np.empty((B, n))
        singular = np.zeros(B, dtype=bool)
        P = list(self.arm.passive)
        ref: np.ndarray | None = None  # σ_min(M[P,P]) per state, computed when first needed
        use = np.asarray(index, dtype=np.intp)
        for c in self.controllers:
            rows = np.flatnonzero(use == c.index)
            if rows.size == 0:
                continue
            S, U = list(c.regulated), list(c.free)
            A = M_P[rows][:, :, U]
            if not c.collocated:
                if A.shape[1] == 1:
                    smin = np.abs(A[:, 0, 0])
                else:
                    smin = np.linalg.svd(A, compute_uv=False)[:, -1]
                if ref is None:
                    MPP = M_P[:, :, P]
                    ref = MPP[:, 0, 0] if len(P) == 1 else np.linalg.eigvalsh(MPP)[:, 0]
                bad = smin < self.singular_tol * ref[rows]
                if bad.any():
                    singular[rows[bad]] = True
                    use = use.copy()
                    use[rows[bad]] = 0
                    rows = rows[~bad]
                    A = A[~bad]
            qdd_S = pd(rows, c.index)[:, S]
            rhs = -h_P[rows] - np.einsum("bps,bs->bp", M_P[rows][:, :, S], qdd_S)
            qdd[np.ix_(rows, S)] = qdd_S  # type: ignore[arg-type]
            qdd[np.ix_(rows, U)] = np.linalg.solve(A, rhs[..., None])[..., 0]  # type: ignore[arg-type]
        fallback = np.flatnonzero(singular)
        if fallback.size:
            c = self.controllers[0]
            S, U = list(c.regulated), list(c.free)
            qdd_S = pd(fallback, 0)[:, S]
            rhs = -h_P[fallback] - np.einsum("bps,bs->bp", M_P[fallback][:, :, S], qdd_S)
            qdd[np.ix_(fallback, S)] = qdd_S  # type: ignore[arg-type]
            qdd[np.ix_(fallback, U)] = np.linalg.solve(M_P[fallback][:, :, U], rhs[..., None])[..., 0]  # type: ignore[arg-type]
        return qdd, singular

    def torques(
        self,
        index: ArrayLike,
        q: ArrayLike,
        v: ArrayLike,
        goal: ArrayLike,
        a_goal: ArrayLike | None = None,
        gains: tuple[ArrayLike, ArrayLike] | None = None,
    ) -> tuple[Any, Any]:
        """The torques PSC ``index`` applies in states (q, v), as the simulator applies them:
        τ = M(q) q̈ + h(q, v) with the PSC's q̈ (PD law on S toward ``goal``, the passive rows
        solved for U), τ_P = 0, then the torque limits. For running a PSC in another simulator
        or on hardware, one state at a time or in batches.

        Args:
            index: the PSC per state: an int, or ``(B,)`` ints.
            q, v: ``(n,)`` or ``(B, n)``, rad and rad/s.
            goal: ``(n,)`` goal positions (at rest), or ``(2n,)`` [q; v] (a scenario's ``goal``);
                or one per state ``(B, n)`` / ``(B, 2n)``.
            a_goal: desired accelerations ``(n,)`` or ``(B, n)`` added to the PD law (default 0).
            gains: ``(kp, kv)``, each ``(C, n)`` (per PSC and joint), instead of the family's: a
                precise-search run's gains (``result.metrics["schedule"]["kp"]``, ``["kv"]``).

        Returns:
            ``(tau, singular)``: τ ``(n,)`` or ``(B, n)`` in N m, and whether M[P,U] was
            ill-conditioned there (a bool, or ``(B,)``): the collocated PSC's torque is returned
            for such a state, where a rollout with ``singular_policy = "infeasible"`` stops.
        """
        n = self.arm.n
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        single = q.ndim == 1
        qb, vb = np.atleast_2d(q), np.atleast_2d(v)
        if qb.ndim != 2 or qb.shape[1] != n or vb.shape != qb.shape:
            raise SimulationError(f"q and v must both be (n,) or (B, n) with n = {n}, got {q.shape} and {v.shape}")
        g = np.asarray(goal, dtype=float)
        if g.shape[-1:] not in ((n,), (2 * n,)) or g.ndim > 2:
            raise SimulationError(f"goal must be (n,) positions or (2n,) [q; v] with n = {n}, got shape {g.shape}")
        q_goal, v_goal = (g, None) if g.shape[-1] == n else (g[..., :n], g[..., n:])
        idx = np.broadcast_to(np.asarray(index), (qb.shape[0],))
        if not np.issubdtype(idx.dtype, np.integer) or np.any((idx < 0) | (idx >= len(self))):
            raise SimulationError(f"index = {np.asarray(index).tolist()}: PSC indices 0..{len(self) - 1}")
        M, h = self.arm.mass_matrix(qb), self.arm.bias(qb, vb)
        P = list(self.arm.passive)
        per_state = None
        if gains is not None:
            kp, kv = (np.asarray(g, dtype=float) for g in gains)
            if kp.shape != (len(self), n) or kv.shape != (len(self), n):
                raise SimulationError(
                    f"gains must be (kp, kv), each ({len(self)}, {n}) (per PSC and joint), got "
                    f"{kp.shape} and {kv.shape}"
                )
            B = qb.shape[0]
            per_state = (np.broadcast_to(kp, (B, *kp.shape)), np.broadcast_to(kv, (B, *kv.shape)))
        qdd, singular = self.accelerations(
            idx,
            qb,
            vb,
            M[:, P, :],
            h[:, P],
            q_goal,
            v_goal,
            None if a_goal is None else np.asarray(a_goal, dtype=float),
            gains=per_state,
        )
        tau = np.einsum("bij,bj->bi", M, qdd) + h
        tau[:, P] = 0.0
        tau, _ = self.saturate(tau)
        return (tau[0], bool(singular[0])) if single else (tau, singular)

    def saturate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clip τ to the torque limits; return ``(tau, saturated (B,) bool)``."""
        if self.torque_limit is None:
            return tau, np.zeros(tau.shape[0], dtype=bool)
        clipped = np.clip(tau, -self.torque_limit, self.torque_limit)
        return clipped, np.any(clipped != tau, axis=1)


def default_gains(arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    """(kp, kv): the paper's for a 3-joint arm with joint3 passive, else kp = 8, kv = 4."""
    if arm.n == 3 and arm.passive == (2,):
        return np.array(PAPER_KP), np.array(PAPER_KV)
    return np.full(arm.n, DEFAULT_KP), np.full(arm.n, DEFAULT_KV)


def partly_stable_controllers(
    arm: Arm,
    kp: Sequence[float] | np.ndarray | None = None,
    kv: Sequence[float] | np.ndarray | None = None,
    *,
    singular_tol: float = 1e-2,
    singular_policy: str = "infeasible",
    torque_limit: Sequence[float] | np.ndarray | str | None = None,
) -> PSCFamily:
    """All C(n, m) PSCs of ``arm``.

    Index 0 is the collocated PSC (S = actuated joints); the others follow in lexicographic
    order of S. For the paper's arm this is the paper's numbering: 0 ↔ law 1 (q1, q2),
    1 ↔ law 2 (q1, q3), 2 ↔ law 3 (q2, q3).

    Args:
        arm: the arm.
        kp, kv: positive PD gains, one per joint (n,); default: ``default_gains(arm)``.
        singular_tol: relative conditioning threshold for M[P,U] (> 0).
        singular_policy: ``"infeasible"`` or ``"collocated"`` (module doc).
        torque_limit: None (off), ``"urdf"`` (the URDF effort limits of the active joints), or
            one bound per joint (n,) in N m.
    """
    dkp, dkv = default_gains(arm)
    gains = []
    for name, value, default in (("kp", kp, dkp), ("kv", kv, dkv)):
        g = default if value is None else np.asarray(value, dtype=float)
        if g.shape != (arm.n,):
            raise SimulationError(f"{name} must have {arm.n} entries (one per joint), got shape {g.shape}")
        if not np.all(np.isfinite(g)) or np.any(g <= 0):
            raise SimulationError(f"{name} = {g.tolist()}: gains must be finite and > 0")
        gains.append(g)
    if singular_policy not in SINGULAR_POLICIES:
        raise SimulationError(f"singular_policy = {singular_policy!r}; allowed: {', '.join(SINGULAR_POLICIES)}")
    if not (np.isfinite(singular_tol) and singular_tol > 0):
        raise SimulationError(f"singular_tol = {singular_tol}: must be finite and > 0")
    limit = None
    if isinstance(torque_limit, str):
        if torque_limit != "urdf":
            raise SimulationError(f"torque_limit = {torque_limit!r}; allowed: None, 'urdf' or n numbers")
        limit = np.array(arm.model.effortLimit, dtype=float)
        limit[list(arm.passive)] = 0.0
        if np.any(limit[list(arm.active)] <= 0):
            raise SimulationError(f"the URDF's effort limits {limit.tolist()} are not > 0 for every active joint")
    elif torque_limit is not None:
        limit = np.asarray(torque_limit, dtype=float)
        if limit.shape != (arm.n,) or np.any(np.isnan(limit)) or np.any(limit[list(arm.active)] <= 0):
            raise SimulationError(f"torque_limit must be {arm.n} bounds > 0 for active joints, got {torque_limit!r}")
        limit = limit.copy()
        limit[list(arm.passive)] = 0.0  # τ_P = 0 always; a negative passive entry must not clip 0 away from 0
    active, m = arm.active, len(arm.active)
    if math.comb(arm.n, m) > MAX_PSCS:
        raise SimulationError(
            f"C({arm.n}, {m}) = {math.comb(arm.n, m)} partly stable controllers; at most {MAX_PSCS} are generated "
            f"(controllers.MAX_PSCS): make fewer joints passive or use fewer links"
        )
    sets = [active] + [S for S in itertools.combinations(range(arm.n), m) if S != active]
    controllers = tuple(
        PSC(index=k, regulated=S, free=tuple(i for i in range(arm.n) if i not in S), collocated=(S == active))
        for k, S in enumerate(sets)
    )
    return PSCFamily(arm, gains[0], gains[1], controllers, float(singular_tol), singular_policy, limit)
