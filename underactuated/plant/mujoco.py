"""MuJoCo as the plant: a run's own ``robot.urdf`` compiled by MuJoCo, the loop closed by a plan
controller (``control``), which keeps the toolkit's model.

The URDF is compiled as written (MuJoCo's URDF import: inertias, joint axes, the URDF's
``dynamics damping``) with its visuals discarded and nothing fused; contacts and joint limits are
switched off (the toolkit's plans have neither), gravity is the arm's declared gravity (a URDF has
none), and the passive joints get no torque. Each step of ``dt`` advances with ``mj_step`` by the
chosen integrator (``"rk4"``, ``"implicit"`` or ``"implicitfast"``, MuJoCo's own), and the
controller's torque enters as a generalised force the way ``control.closed_loop`` applies it: a
sampled controller's (``sampled = True``) is computed at the step's start and held
(``qfrc_applied``); a switching controller's law is evaluated at every integrator stage with the
step's start time (through MuJoCo's ``mjcb_passive`` callback, restored afterwards), as the
toolkit's simulator does. Needs the optional ``[mujoco]`` extra.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._repr import record_repr
from ..control.closed_loop import ClosedLoop
from ..control.plan import PlanController
from ..exceptions import MissingDependency, SimulationError, URDFError
from ..robot.model import Arm
from ..sim.simulate import DIVERGENCE_BOUND, time_grid

INTEGRATORS = ("rk4", "implicit", "implicitfast")
INSTALL = 'python3 -m pip install ".[mujoco]" in a source checkout of underactuated, or python3 -m pip install mujoco'


def require_mujoco() -> Any:
    """The ``mujoco`` module, or a ``MissingDependency`` naming the extra to install."""
    try:
        import mujoco
    except ImportError as exc:
        raise MissingDependency(f"MuJoCo is not installed ({exc}); the replay in MuJoCo needs it: {INSTALL}") from exc
    return mujoco


@dataclass(frozen=True, eq=False)
class MujocoPlant:
    """A compiled MuJoCo model of an arm.

    Attributes:
        model, data: MuJoCo's ``MjModel`` and ``MjData``.
        qpos, dof: for each of the arm's joints, its address in ``qpos`` and in ``qvel`` ``(n,)``.
        integrator: one of ``INTEGRATORS``.
        dt: MuJoCo's time step, s.
    """

    model: Any
    data: Any
    qpos: np.ndarray
    dof: np.ndarray
    integrator: str
    dt: float

    def __repr__(self) -> str:
        return record_repr("MujocoPlant", joints=int(self.qpos.size), integrator=self.integrator, dt=self.dt)

    @property
    def n(self) -> int:
        return int(self.qpos.size)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo's M(q) ``(n, n)`` in the arm's joint order, kg m²."""
        mujoco = require_mujoco()
        d = self.data
        d.qpos[self.qpos] = q
        mujoco.mj_forward(self.model, d)
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, d, full)
        return full[np.ix_(self.dof, self.dof)]

    def bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """MuJoCo's Coriolis, centrifugal and gravity forces ``(n,)`` (``qfrc_bias``), N m."""
        mujoco = require_mujoco()
        d = self.data
        d.qpos[self.qpos], d.qvel[self.dof] = q, v
        mujoco.mj_forward(self.model, d)
        return np.array(d.qfrc_bias[self.dof])


def mujoco_plant(urdf: str, arm: Arm, dt: float, integrator: str = "rk4") -> MujocoPlant:
    """Compile the URDF text ``urdf`` of ``arm`` (its ``robot.urdf``) for steps of ``dt`` s (module doc)."""
    mujoco = require_mujoco()
    if integrator not in INTEGRATORS:
        raise SimulationError(f"integrator = {integrator!r}; allowed: {', '.join(INTEGRATORS)}")
    if not (np.isfinite(dt) and dt > 0):
        raise SimulationError(f"dt = {dt}: MuJoCo's step must be a finite number of seconds > 0")
    start = urdf.find("<robot")
    close = urdf.find(">", start)
    if start < 0 or close < 0:
        raise URDFError("the robot file is not a URDF (no <robot> element); MuJoCo cannot compile it")
    head = '<mujoco><compiler discardvisual="true" fusestatic="false" balanceinertia="false"/></mujoco>'
    text = urdf[: close + 1] + head + urdf[close + 1 :]
    try:
        model = mujoco.MjModel.from_xml_string(text)
    except ValueError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise URDFError(f"MuJoCo cannot compile {arm.name}'s URDF: {first}") from exc
    model.opt.timestep = float(dt)
    model.opt.gravity[:] = arm.gravity
    model.opt.integrator = {
        "rk4": mujoco.mjtIntegrator.mjINT_RK4,
        "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
        "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    }[integrator]
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    missing = [j for j in arm.joint_names if j not in names]
    if missing or model.njnt != arm.n:
        raise URDFError(
            f"MuJoCo compiled joints {names} from {arm.name}'s URDF, the arm has {list(arm.joint_names)}: "
            "replay needs the same joints"
        )
    ids = [names.index(j) for j in arm.joint_names]
    qpos = np.array([model.jnt_qposadr[j] for j in ids], dtype=np.intp)
    dof = np.array([model.jnt_dofadr[j] for j in ids], dtype=np.intp)
    return MujocoPlant(model, mujoco.MjData(model), qpos, dof, integrator, float(dt))


def run_mujoco(plant: MujocoPlant, controller: PlanController, x0: np.ndarray, T: float) -> ClosedLoop:
    """Close the loop in MuJoCo from ``x0 (2n,)`` for ``T`` s at the plant's step (module doc).
    The controller is called once per step with the state in its ``convention``."""
    mujoco = require_mujoco()
    n = plant.n
    if controller.n != n:
        raise SimulationError(f"the controller is for {controller.n} joints, the MuJoCo plant has {n}")
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (2 * n,) or not np.all(np.isfinite(x0)):
        raise SimulationError(f"x0 must be (2n,) = ({2 * n},) finite numbers, got shape {x0.shape}")
    dt = plant.dt
    N = time_grid(float(T), dt)
    m, d = plant.model, plant.data
    mujoco.mj_resetData(m, d)
    d.qpos[plant.qpos], d.qvel[plant.dof] = x0[:n], x0[n:]
    controller.reset()
    conv = controller.convention
    q = np.empty((N + 1, n))
    v = np.empty((N + 1, n))
    tau = np.zeros((N + 1, n))
    stop, diverged = N, False
    step_time = [0.0]

    def law(qk: np.ndarray, vk: np.ndarray) -> np.ndarray:
        X = np.concatenate([qk, vk])[None]
        if conv is not None:
            X = conv.from_toolkit(X)
        return controller.batch(step_time[0], X)[0]

    def passive(_m: Any, dd: Any) -> None:  # every RK4 stage: the law at the stage's state
        dd.qfrc_passive[plant.dof] += law(dd.qpos[plant.qpos], dd.qvel[plant.dof])

    previous = mujoco.get_mjcb_passive()
    if not controller.sampled:
        mujoco.set_mjcb_passive(passive)
    try:
        for k in range(N + 1):
            q[k], v[k] = d.qpos[plant.qpos], d.qvel[plant.dof]
            if not (np.all(np.isfinite(q[k])) and np.all(np.abs(np.r_[q[k], v[k]]) < DIVERGENCE_BOUND)):
                q[k:], v[k:], tau[k:] = q[k - 1], v[k - 1], tau[k - 1]
                stop, diverged = k - 1, True
                break
            step_time[0] = k * dt
            tau[k] = law(q[k], v[k])
            if k == N:
                break
            d.qfrc_applied[:] = 0.0
            if controller.sampled:
                d.qfrc_applied[plant.dof] = tau[k]
            mujoco.mj_step(m, d)
    finally:
        mujoco.set_mjcb_passive(previous)
    return ClosedLoop(np.arange(N + 1) * dt, q, v, tau, diverged, stop)
