"""Alias kept for one release: this module moved to ``underactuated.robot.collision``; import that
in new code."""

import importlib
import sys

from .robot.collision import *  # noqa: F403 - the names, for type checkers

sys.modules[__name__] = importlib.import_module("underactuated.robot.collision")
