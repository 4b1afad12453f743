"""Alias kept for one release: this module moved to ``underactuated.search.algorithms`` (the
stage contract is ``underactuated.search.stages``); import that in new code."""

import importlib
import sys

from .search.algorithms import *  # noqa: F403 - the names, for type checkers

sys.modules[__name__] = importlib.import_module("underactuated.search.algorithms")
