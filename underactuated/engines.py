"""Alias kept for one release: this module moved to ``underactuated.sim.engines``, and
``make_engine`` to ``underactuated.scenario.runtime`` (``underactuated.make_engine``); import
those in new code."""

from .scenario.runtime import make_engine
from .sim.engines import *  # noqa: F403 - the names of the old module
from .sim.engines import BACKENDS, Engine, PinocchioEngine

__all__ = ["BACKENDS", "Engine", "PinocchioEngine", "make_engine"]
