"""Cost terms for the tests (``cost_terms = ["cost_terms:name"]``): module-level functions of
the raw scores, as a user writes them."""

import numpy as np


def final_speed(raw):
    """1e6 × max |q̇(T)| per row: a penalty on arriving with speed."""
    return 1e6 * np.abs(raw.final_v).max(axis=1)


def wrong_shape(raw):
    return np.zeros(3)


def raises(raw):
    """A cost term with a bug: it raises."""
    raise RuntimeError("boom in the term")


def exits(raw):
    """A cost term that calls sys.exit (as a script would)."""
    import sys

    sys.exit(3)
