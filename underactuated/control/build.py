"""Controllers of a run and of a polished motion, with their scenario's goal, limits and hold.

``Result.controller()`` and ``Polished.controller()`` call these; they read the scenario by its
public attributes (``runtime.task``, ``schedule``, ``T``, ``dt``), so this layer never imports it.
The hold's torque bound is the scenario's ``torque_limit`` where it has one, else the URDF's effort
limits (where > 0); the switching and the polished laws are clipped as the scenario says (the
PSC saturation; the polished controller by the same ``torque_limit``, none without one).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .convention import convention as make_convention
from .feedback import FeedbackController
from .hold import Hold, lqr_hold
from .switching import SwitchingController


def _hold(scenario: Any, hold: bool | Hold, **lqr: Any) -> Hold | None:
    if isinstance(hold, Hold):
        return hold
    if not hold:
        return None
    task = scenario.runtime.task  # the PSCs' torque limit (passive entries 0), else the URDF's efforts
    return lqr_hold(task.arm, task.goal, scenario.dt, limit=task.controllers.torque_limit, **lqr)


def switching_controller(
    scenario: Any,
    genes: Any,
    reals: Any = None,
    *,
    hold: bool | Hold = True,
    convention: str | None = None,
    **lqr: Any,
) -> SwitchingController:
    """The ``SwitchingController`` of ``genes (K,)`` and ``reals (D,) | None`` on ``scenario``,
    ending in its LQR hold (``hold=True``; ``lqr``: ``Q``, ``R``, ``region`` of ``lqr_hold``), a
    given ``Hold``, or none (``hold=False``); ``convention``: the angles of the states it is given."""
    task = scenario.runtime.task
    return SwitchingController(
        task.controllers,
        np.asarray(genes),
        task.goal,
        scenario.T,
        scenario.dt,
        scenario.schedule(reals, 1),
        hold=_hold(scenario, hold, **lqr),
        convention=make_convention(task.arm, convention),
    )


def feedback_controller(
    polished: Any,
    scenario: Any,
    *,
    hold: bool | Hold = True,
    convention: str | None = None,
    **lqr: Any,
) -> FeedbackController:
    """The ``FeedbackController`` of a ``Polished`` motion of ``scenario`` (hold and convention as
    ``switching_controller``)."""
    task = scenario.runtime.task
    return FeedbackController(
        polished.u,
        polished.K,
        polished.xs,
        tuple(polished.active),
        scenario.dt,
        limit=task.controllers.torque_limit,
        hold=_hold(scenario, hold, **lqr),
        convention=make_convention(task.arm, convention),
    )
