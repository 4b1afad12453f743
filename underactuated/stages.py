"""Alias kept for one release: the stages' algorithms moved to ``underactuated.search.algorithms``
(and the stage contract to ``underactuated.search.stages``); import those in new code."""

import sys

from .search import algorithms
from .search.algorithms import *  # noqa: F403 - the names, for type checkers

sys.modules[__name__] = algorithms
