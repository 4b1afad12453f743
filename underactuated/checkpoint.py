"""Alias kept for one release: checkpoints moved to ``underactuated.search.checkpoint``; import
that in new code."""

import sys

from .search import checkpoint
from .search.checkpoint import *  # noqa: F403 - the names, for type checkers

sys.modules[__name__] = checkpoint
