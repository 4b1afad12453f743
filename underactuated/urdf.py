"""Alias kept for one release: this module moved to ``underactuated.robot.urdf``; import that
in new code."""

import importlib
import sys

from .robot.urdf import *  # noqa: F403 - the names, for type checkers

sys.modules[__name__] = importlib.import_module("underactuated.robot.urdf")
