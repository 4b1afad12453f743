"""Alias kept for one release: this module moved to ``underactuated.scenario.space``; import
that in new code."""

import importlib
import sys

from .scenario.space import *  # noqa: F403 - the names, for type checkers

sys.modules[__name__] = importlib.import_module("underactuated.scenario.space")
