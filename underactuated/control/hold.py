"""The hold at the goal: an infinite-horizon discrete LQR on the active joints' torques.

Linearise ẋ = f(x, τ) about the goal x* = [q*; 0] with τ_A = u* (the active joints' gravity
torque there) and τ_P = 0, from the arm's own Pinocchio model (``computeABADerivatives``, with the
viscous damping's −M⁻¹D; Coulomb friction is zero at rest and left out). Discretise with the torque
held over each sample period dt (zero-order hold, ``expm`` of the augmented matrix), solve the
discrete Riccati equation (``scipy.linalg.solve_discrete_are``) and take

    τ_A = u* − K (x ⊖ x*),   τ_P = 0,   then clip to the torque limits,

where ⊖ wraps each joint's angle error into [−π, π) (revolute joints: q and q + 2π are the same
pose, as in the acrobot benchmark's success test). The goal must be an equilibrium the arm can
hold with τ_P = 0: the passive joints' gravity torque at q* must vanish (the upright acrobot, any
rest pose of an arm without gravity load); otherwise no hold exists and ``lqr_hold`` says so.

Where the linearisation is not controllable (a passive joint without gravity load at the goal,
as in the paper's horizontal plane: no linear feedback moves it), the LQR acts on the
controllable subspace (Kalman decomposition) and the rest keeps its open-loop modes, eigenvalue 1:
the hold then keeps the active joints at the goal and the passive ones stay because they are at
rest (``Hold.uncontrollable`` counts those directions).

Switching rule: a controller that ends in a hold switches to it at t ≥ T, or
earlier as soon as the state enters the hold's region (x ⊖ x*)ᵀ P (x ⊖ x*) ≤ ``region`` (when a
region is set), and stays in it (``reset()`` clears that).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg

from .._repr import record_repr
from ..exceptions import SimulationError
from ..robot.model import Arm

#: The passive gravity torque at the goal above which it is not an equilibrium, N m.
EQUILIBRIUM_TOL = 1e-9


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped into [−π, π), same shape."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True, eq=False)
class Hold:
    """An LQR hold at a goal (module doc).

    Attributes:
        goal: x* ``(2n,)`` = [q*; 0], rad and rad/s.
        u: the torque at the goal ``(n,)``, N m (zero on the passive joints).
        K: feedback gain ``(m, 2n)`` on the active joints (``active``).
        P: the Riccati solution ``(2n, 2n)``.
        A, B: the discrete linearisation ``(2n, 2n)``, ``(2n, m)`` at ``dt``.
        eigenvalues: of the closed loop A − B K ``(2n,)``, all inside the unit circle.
        active: the actuated joints (0-based).
        dt: the sample period the gain was computed for, s.
        limit: per-joint |τ| bound ``(n,)``, N m (inf: none).
        region: the hold engages early where (x ⊖ x*)ᵀ P (x ⊖ x*) ≤ region; None: only at t ≥ T.
        uncontrollable: state directions the active torques cannot move at the goal (module doc):
            0 for an arm whose passive joints carry a gravity load there (the acrobot upright);
            > 0 for one without (the paper's horizontal arm), whose passive joints then stay
            only because they are at rest: those eigenvalues are 1.
    """

    goal: np.ndarray
    u: np.ndarray
    K: np.ndarray
    P: np.ndarray
    A: np.ndarray
    B: np.ndarray
    eigenvalues: np.ndarray
    active: tuple[int, ...]
    dt: float
    limit: np.ndarray
    region: float | None = None
    uncontrollable: int = 0

    def __repr__(self) -> str:
        return record_repr(
            "Hold",
            dt=self.dt,
            spectral_radius=float(np.abs(self.eigenvalues).max()),
            region=self.region,
        )

    def error(self, x: np.ndarray) -> np.ndarray:
        """x ⊖ x* ``(B, 2n)`` for states ``(B, 2n)`` (angles wrapped)."""
        n = self.goal.size // 2
        dx = x - self.goal
        dx[:, :n] = wrap(dx[:, :n])
        return dx

    def torque(self, x: np.ndarray) -> np.ndarray:
        """τ ``(B, n)`` in N m for states ``(B, 2n)``."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        tau = np.zeros((x.shape[0], self.goal.size // 2))
        tau[:] = self.u
        tau[:, list(self.active)] -= self.error(x) @ self.K.T
        return np.clip(tau, -self.limit, self.limit)

    def inside(self, x: np.ndarray) -> np.ndarray:
        """Whether states ``(B, 2n)`` are in the hold's region ``(B,)`` (all False without one)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        if self.region is None:
            return np.zeros(x.shape[0], dtype=bool)
        dx = self.error(x)
        return np.einsum("bi,ij,bj->b", dx, self.P, dx) <= self.region


def linearise(arm: Arm, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A_c ``(2n, 2n)``, B_c ``(2n, m)``, u* ``(n,)``): the continuous linearisation at the goal
    x* = [q*; 0] with its holding torque u* (module doc)."""
    n, act, pas = arm.n, list(arm.active), list(arm.passive)
    q = np.asarray(goal[:n], dtype=float)
    g = pin.rnea(arm.model, arm.data, q, np.zeros(n), np.zeros(n))
    if np.abs(g[pas]).max() > EQUILIBRIUM_TOL * max(1.0, float(np.abs(g).max())):
        raise SimulationError(
            f"the goal q* = {np.round(q, 6).tolist()} is not an equilibrium with the passive joints free: "
            f"their gravity torque there is {np.round(g[pas], 6).tolist()} N m, so no hold can keep the arm "
            "there; choose a goal where it is 0 (e.g. upright or hanging for a vertical arm) or hold=False"
        )
    u = np.zeros(n)
    u[act] = g[act]
    pin.computeABADerivatives(arm.model, arm.data, q, np.zeros(n), u)
    dq = np.array(arm.data.ddq_dq)
    minv = np.array(arm.data.Minv)
    minv = np.triu(minv) + np.triu(minv, 1).T
    dv = np.array(arm.data.ddq_dv) - minv @ np.diag(arm.damping)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n], A[n:, n:] = dq, dv
    B = np.zeros((2 * n, len(act)))
    B[n:] = minv[:, act]
    return A, B, u


def discretise(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation (A_d, B_d) of ẋ = A x + B u at ``dt`` s."""
    s, m = A.shape[0], B.shape[1]
    aug = np.zeros((s + m, s + m))
    aug[:s, :s], aug[:s, s:] = A, B
    e = scipy.linalg.expm(aug * dt)
    return e[:s, :s], e[:s, s:]


def lqr_hold(
    arm: Arm,
    goal: np.ndarray,
    dt: float,
    *,
    Q: np.ndarray | None = None,
    R: np.ndarray | None = None,
    limit: np.ndarray | None = None,
    region: float | None = None,
) -> Hold:
    """The LQR hold of ``arm`` at ``goal`` for a controller sampled every ``dt`` s (module doc).

    Args:
        goal: x* ``(2n,)`` (its velocities must be 0) or q* ``(n,)``.
        dt: sample period, s.
        Q: state weight ``(2n, 2n)`` or its diagonal ``(2n,)``; default 10 on angles, 1 on velocities.
        R: torque weight ``(m, m)`` or its diagonal ``(m,)``; default 1 per active joint.
        limit: per-joint |τ| bound ``(n,)``, N m; default the URDF's effort limits where > 0, else none.
        region: the early-engagement level of (x ⊖ x*)ᵀ P (x ⊖ x*); None: engage at t ≥ T only.
    """
    n, m = arm.n, len(arm.active)
    x_goal = np.asarray(goal, dtype=float).reshape(-1)
    if x_goal.shape == (n,):
        x_goal = np.concatenate([x_goal, np.zeros(n)])
    if x_goal.shape != (2 * n,) or not np.all(np.isfinite(x_goal)):
        raise SimulationError(f"goal must be (n,) = ({n},) or (2n,) = ({2 * n},) finite numbers, got {np.shape(goal)}")
    if np.any(x_goal[n:] != 0):
        raise SimulationError(f"the hold's goal must be at rest, got velocities {x_goal[n:].tolist()}")
    if not (np.isfinite(dt) and dt > 0):
        raise SimulationError(f"dt = {dt}: the hold's sample period must be a finite number of seconds > 0")
    Qm = np.diag(np.r_[np.full(n, 10.0), np.ones(n)]) if Q is None else _weight("Q", Q, 2 * n)
    Rm = np.eye(m) if R is None else _weight("R", R, m)
    if region is not None and not (np.isfinite(region) and region > 0):
        raise SimulationError(f"region = {region}: must be a finite number > 0, or None")
    lim = _limit(arm, limit)
    A, B, u = linearise(arm, x_goal)
    Ad, Bd = discretise(A, B, float(dt))
    K, P, uncontrollable = _lqr(Ad, Bd, Qm, Rm)
    eig = np.linalg.eigvals(Ad - Bd @ K)
    if uncontrollable == 0 and np.abs(eig).max() >= 1.0:
        raise SimulationError(f"no LQR hold at the goal: the closed loop is unstable (|λ| max {np.abs(eig).max():.6g})")
    if region is not None and uncontrollable:
        raise SimulationError(
            f"region = {region}: this hold leaves {uncontrollable} state direction(s) uncontrolled, so it has "
            "no region of attraction to enter; use region=None (engage at t >= T)"
        )
    for a in (x_goal, u, K, P, Ad, Bd, eig, lim):
        a.setflags(write=False)
    return Hold(
        x_goal,
        u,
        K,
        P,
        Ad,
        Bd,
        eig,
        arm.active,
        float(dt),
        lim,
        None if region is None else float(region),
        uncontrollable,
    )


def _lqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """(K, P, u): the discrete LQR gain on the controllable subspace of (A, B) and the number u
    of uncontrollable directions, which keep their open-loop modes (K is 0 on them)."""
    s = A.shape[0]
    ctrb = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(s)])
    U, sv, _ = np.linalg.svd(ctrb)
    r = int(np.sum(sv > 1e-9 * sv[0])) if sv.size and sv[0] > 0 else 0
    if r == 0:
        raise SimulationError("no hold at the goal: the active torques move no state direction there")
    Tm = U  # orthonormal: the first r columns span the controllable subspace
    At, Bt, Qt = Tm.T @ A @ Tm, Tm.T @ B, Tm.T @ Q @ Tm
    Acc, Bc, Qcc = At[:r, :r], Bt[:r], Qt[:r, :r]
    try:
        Pc = scipy.linalg.solve_discrete_are(Acc, Bc, Qcc, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SimulationError(
            f"no LQR hold at the goal: the Riccati equation has no stabilising solution ({exc})"
        ) from exc
    Kc = np.linalg.solve(R + Bc.T @ Pc @ Bc, Bc.T @ Pc @ Acc)
    K = np.hstack([Kc, np.zeros((B.shape[1], s - r))]) @ Tm.T
    P = Tm[:, :r] @ Pc @ Tm[:, :r].T
    return K, P, s - r


def _weight(name: str, value: np.ndarray, size: int) -> np.ndarray:
    w = np.asarray(value, dtype=float)
    w = np.diag(w) if w.ndim == 1 else w
    if w.shape != (size, size) or not np.all(np.isfinite(w)):
        raise SimulationError(f"{name} must be ({size}, {size}) or its diagonal ({size},), got shape {np.shape(value)}")
    low = np.linalg.eigvalsh(0.5 * (w + w.T)).min()
    if (name == "R" and low <= 0) or low < 0:
        need = "positive definite" if name == "R" else "positive semi-definite"
        raise SimulationError(f"{name} must be symmetric {need}, got {w.tolist()}")
    return w


def _limit(arm: Arm, limit: np.ndarray | None) -> np.ndarray:
    n = arm.n
    if limit is None:
        lim = np.array(arm.model.effortLimit, dtype=float)
        lim[lim <= 0] = np.inf
    else:
        lim = np.asarray(limit, dtype=float).copy()
        if lim.shape != (n,) or np.any(np.isnan(lim)) or np.any(lim[list(arm.active)] <= 0):
            raise SimulationError(f"limit must be {n} bounds > 0 on the active joints, N m, got {limit!r}")
    lim[list(arm.passive)] = 0.0
    return lim
