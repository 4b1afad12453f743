"""Alias kept for one release: this module moved to ``underactuated.robot.spec``; import that
in new code."""

import importlib
import sys

from .robot.spec import *  # noqa: F403 - the names, for type checkers

sys.modules[__name__] = importlib.import_module("underactuated.robot.spec")
