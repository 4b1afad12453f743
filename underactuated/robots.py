"""The shipped arms, ``underactuated.robots`` (``names``, ``path``, ``spec``, ``load``, ``build``):
the registry module ``underactuated.robot.registry`` under its public name."""

import importlib
import sys

from .robot.registry import *  # noqa: F403 - the names, for type checkers

sys.modules[__name__] = importlib.import_module("underactuated.robot.registry")
