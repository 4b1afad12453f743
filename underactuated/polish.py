"""Alias kept for one release: the optimal-control polish is now ``underactuated.oc`` (``settings``,
``problem``, ``solve``, ``files``); new code imports that. The public names resolve here as before.

Importing this module does not import crocoddyl, like ``underactuated.oc``.
"""

from __future__ import annotations

from . import oc
from .oc import *  # noqa: F403 - the public names of oc, as this module had them

__all__ = list(oc.__all__)
