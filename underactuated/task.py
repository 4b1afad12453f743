"""Alias kept for one release: this module moved to ``underactuated.sim.task``; import that
in new code."""

import importlib
import sys

from .sim.task import *  # noqa: F403 - the names, for type checkers

sys.modules[__name__] = importlib.import_module("underactuated.sim.task")
