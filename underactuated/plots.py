"""Alias kept for one release: this module moved to ``underactuated.viz.plots``; import that
in new code."""

import importlib
import sys

from .viz.plots import *  # noqa: F403 - the names, for type checkers

sys.modules[__name__] = importlib.import_module("underactuated.viz.plots")
