"""What an answer does, measured by the reference: ``replay`` (the end-of-run replay at dt/10 and
the task's tolerances, ``violations``) -> ``metrics`` (``result.json``'s metrics, the cross-check
between the search engine and the reference, ``finite_or_null``) -> ``answer`` (``measure``: genes
in, the reference's evaluation, trajectory and metrics out, for ``search.optimize`` and
``Result.from_genes`` alike).
"""

from __future__ import annotations

from .answer import Measured, check_answer, measure
from .metrics import CROSS_CHECK_TOLERANCE, cross_check, finite_or_null, result_metrics
from .replay import FACTOR, fine_engine, fine_task, replay_check, violations

__all__ = [
    "CROSS_CHECK_TOLERANCE",
    "FACTOR",
    "Measured",
    "check_answer",
    "cross_check",
    "fine_engine",
    "fine_task",
    "finite_or_null",
    "measure",
    "replay_check",
    "result_metrics",
    "violations",
]
