"""Alias kept for one release: the optimal-control polish is now ``underactuated.oc`` (``settings``,
``problem``, ``solve``, ``files``); new code imports that. The public names resolve here as before.

Importing this module does not import crocoddyl, like ``underactuated.oc``.
"""

from __future__ import annotations

from .exceptions import PolishError, PolishUnavailable
from .oc import (
    INSTALL_HINT,
    INTEGRATION_WARNING,
    KNOWN_GOOD,
    POLISH_FILES,
    Polished,
    PolishSettings,
    StageInfo,
    actuation_model,
    as_trajectory,
    both_motions,
    build_problem,
    load_both,
    motion_metrics,
    polish,
    replay,
    require_crocoddyl,
    save_polished,
)

__all__ = [
    "INSTALL_HINT",
    "INTEGRATION_WARNING",
    "KNOWN_GOOD",
    "POLISH_FILES",
    "PolishError",
    "PolishSettings",
    "PolishUnavailable",
    "Polished",
    "StageInfo",
    "actuation_model",
    "as_trajectory",
    "both_motions",
    "build_problem",
    "load_both",
    "motion_metrics",
    "polish",
    "replay",
    "require_crocoddyl",
    "save_polished",
]
