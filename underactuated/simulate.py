"""Alias kept for one release: this module moved to ``underactuated.sim.simulate``; import that
in new code."""

import importlib
import sys

from .sim.simulate import *  # noqa: F403 - the names, for type checkers

sys.modules[__name__] = importlib.import_module("underactuated.sim.simulate")
