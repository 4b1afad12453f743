"""Optimal-control polish of a switching motion with crocoddyl (the ``oc`` extra).

``polish(result)`` turns a ``Result`` of ``optimize`` into a time-varying feedback controller
(u_k, K_k) for the same arm and task, found by crocoddyl's FDDP warm-started from the switching
motion (its states ``result.trajectory.q``/``.v`` and torques ``.tau``). It is not the search's
single-gene polish stage (``stages``): that one changes a PSC sequence, this one leaves PSCs behind.

The optimal-control problem, over the scenario's N = T/dt steps:

- dynamics: Pinocchio's ABA of ``arm.model`` (``DifferentialActionModelFreeFwdDynamics``),
  integrated by RK4 at dt with the control held over each step (``IntegratedActionModelRK``);
- controls: u ``(m,)`` on the active joints only, through ``PassiveJointActuation``: the
  generalised force into ABA is S u − D v, with S ``(n, m)`` selecting the active joints and D
  the URDF viscous damping the toolkit applies itself (``Arm.joint_friction``; Pinocchio's ABA does
  not). The applied passive torque is zero by construction. Coulomb friction (F sign v, not
  smooth) is refused;
- running costs (integrated by RK4, so each is a rate times dt; crocoddyl's quadratic is ½‖r‖²):
  ``control_weight`` ½‖u‖², ``state_weight`` ½‖x − x_goal‖², obstacle clearance (below) and, for
  tracking tasks, ``path_weight`` ½‖tip − closest path point‖²;
- terminal cost: w ½‖x_N − x_goal‖², w raised by continuation over ``terminal_weights`` (each
  stage warm-started from the previous solution; the path weight rises with it), plus the
  clearance and path terms at x_N.

Clearance. Each link is a capsule of radius r around a segment (``Scene.capsules``); points are
placed along the segment, both ends included, with spacing s ≤ ``point_spacing``. Every point
of the segment lies within s/2 of a sample point, and the distance to any set is 1-Lipschitz, so
point distances ≥ r + margin + s/2 guarantee a capsule clearance ≥ margin (for a box or capsule
obstacle; a Python residual with crocoddyl's quadratic barrier). For a sphere (a circle in the
plane) of radius R the bound is tighter: if both ends of a chord of length s are at least ρ from
the centre, every point of it is at least sqrt(ρ² − s²/4) from it, so ρ = sqrt((R + r + margin)²
+ s²/4) suffices (C++ frame-translation residuals with ``ActivationModel2NormBarrier``). The
margin is the scenario's ``clearance_margin`` plus ``clearance_buffer`` (the barrier is a
penalty: its optimum may enter the band by a little). Clearance is enforced at the RK4 stages
and nodes, like the toolkit's own measure (coal, at the samples t_i).

Every metric comes from replaying the controller in the toolkit's own simulator (``replay``:
Pinocchio forward dynamics ``Arm.forward_dynamics``, RK4; τ_A = u_k + K_k (x*_k − x(t_k)) held
over [t_k, t_k+1), τ_P = 0), at dt and at dt/``substeps`` to bound the integration error.

Signals. SIGINT and SIGTERM do not stop the process while a polish runs (``Interrupts``: C++
calls back into Python, and an exception raised there aborts it): the solve ends after at most
one more FDDP iteration and ``polish`` raises ``PolishInterrupted`` (a ``KeyboardInterrupt``) with
the best iterate; ``underactuated polish`` then writes nothing and exits 130 / 143.

Cost terms. A run's ``"module:function"`` cost terms only score the polished motion (its
``objective``); the solve never uses them. Those of a loaded run are not imported (importing runs
the code a received ``result.json`` names) unless ``polish(..., trust_cost_terms=True)``
(``--trust-cost-terms``): left out, they are listed in ``metrics["cost_terms_skipped"]``.

crocoddyl is imported on first use (``require_crocoddyl``), never by ``import underactuated``;
a missing crocoddyl or a Pinocchio it was not built against (an ABI mismatch segfaults inside
crocoddyl's frame residuals) raises ``PolishUnavailable`` with the install command.

The subpackage, one job per file (each imports only the ones before it): ``settings``
(``PolishSettings``, ``require_crocoddyl``), ``problem`` (the crocoddyl models, costs and
``build_problem``), ``interrupts`` (SIGINT and SIGTERM while FDDP runs), ``solve`` (the FDDP
stages, ``replay``, ``motion_metrics``, ``polish`` and its ``Polished``) and ``files``
(``save_polished``, ``load_both``, ``both_motions``). The module
``underactuated.polish`` is an alias of it kept for one release.
"""

from ..exceptions import PolishError, PolishUnavailable
from .files import POLISH_FILES, PolishedPlan, as_trajectory, both_motions, load_both, load_plan, save_polished
from .interrupts import Interrupts, PolishInterrupted
from .problem import actuation_model, build_problem
from .settings import INSTALL_HINT, KNOWN_GOOD, PolishSettings, require_crocoddyl
from .solve import (
    INTEGRATION_WARNING,
    Polished,
    StageInfo,
    closest_contact,
    describe_contact,
    motion_metrics,
    polish,
    replay,
)

__all__ = [
    "INSTALL_HINT",
    "INTEGRATION_WARNING",
    "KNOWN_GOOD",
    "POLISH_FILES",
    "Interrupts",
    "PolishError",
    "PolishInterrupted",
    "PolishSettings",
    "PolishUnavailable",
    "Polished",
    "StageInfo",
    "actuation_model",
    "as_trajectory",
    "both_motions",
    "build_problem",
    "closest_contact",
    "describe_contact",
    "load_both",
    "load_plan",
    "PolishedPlan",
    "motion_metrics",
    "polish",
    "replay",
    "require_crocoddyl",
    "save_polished",
]
