"""Plans as controllers that another simulator or a robot can run.

- ``SwitchingController``: a run's PSC sequence with the simulator's exact law (``switching``).
- ``FeedbackController``: a polished motion's sampled feedback u_k + K_k (x*_k − x) (``feedback``).
- ``Hold`` / ``lqr_hold``: the infinite-horizon LQR at the goal either can end in (``hold``).
- ``Observer`` / ``Observed``: an α-β state estimate in front of any of them (``observer``).
- ``closed_loop``: the toolkit's RK4 plant closing the loop with any of them (``closed_loop``).
- ``Convention`` / ``convention``: states in another tool's angles (``convention``).

Every controller offers ``ctrl(t, x)``, ``ctrl.batch(t, X)``, ``ctrl.get_control_output(x, t)``
and ``ctrl.reset()`` (``plan``). ``Result.controller()`` and ``Polished.controller()`` build them.
"""

from .build import feedback_controller, switching_controller
from .closed_loop import ClosedLoop, closed_loop
from .convention import CONVENTIONS, Convention, convention, hanging_angle
from .feedback import FeedbackController
from .hold import Hold, linearise, lqr_hold, wrap
from .observer import Observed, Observer
from .plan import PlanController
from .switching import SwitchingController

__all__ = [
    "CONVENTIONS",
    "ClosedLoop",
    "Convention",
    "FeedbackController",
    "Hold",
    "Observed",
    "Observer",
    "PlanController",
    "SwitchingController",
    "closed_loop",
    "convention",
    "feedback_controller",
    "hanging_angle",
    "linearise",
    "lqr_hold",
    "switching_controller",
    "wrap",
]
