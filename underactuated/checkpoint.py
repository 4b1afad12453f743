"""Alias kept for one release: this module moved to ``underactuated.search.checkpoint``; import that
in new code."""

import importlib
import sys

from .search.checkpoint import *  # noqa: F403 - the names, for type checkers

sys.modules[__name__] = importlib.import_module("underactuated.search.checkpoint")
