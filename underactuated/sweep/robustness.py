"""The robustness suite on Dask: one task per category, each loading the plan from its folder.

``plan_controller(folder, observer)`` is what ``underactuated robustness`` scores: a run folder's
switching controller with its hold, or a ``polished/`` folder's feedback controller, optionally
behind a ``control.Observer``. ``robustness_on_dask(folder, address, ...)`` submits one task per
category to the scheduler at ``address`` (``"local"``: an embedded LocalCluster, as ``sweep``
makes), each worker loading the plan from the folder (a path the workers share, as a sweep's
cells do), and merges their reports (``robustness.suite.merge_reports``): the same rows and
scores as one process gives, for the same seed.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from ..robustness.categories import check_categories
from ..robustness.suite import Report, merge_reports, robustness

__all__ = ["category_report", "plan_controller", "robustness_on_dask"]


def plan_controller(folder: Any, observer: tuple[float, float, float] | None = None) -> tuple[Any, Any]:
    """(scenario, controller) of a run folder or of its ``polished/`` folder (module doc)."""
    from ..results import load_result

    path = Path(folder)
    if (path / "polish.json").exists():
        from ..oc.files import load_plan

        result, plan = load_plan(path)
        controller = plan.controller(result, hold=True)
    else:
        result = load_result(path)
        controller = result.controller(hold=True)
    if observer is not None:
        from ..control.observer import Observed, Observer

        controller = Observed(controller, Observer(result.scenario.dt, *observer))
    return result.scenario, controller


def category_report(folder: str, category: str, observer: Any, settings: dict[str, Any]) -> Report:
    """The Dask task: the suite of one category for the plan in ``folder``."""
    scenario, controller = plan_controller(folder, observer)
    return robustness(scenario, controller, categories=[category], **settings)


def robustness_on_dask(
    folder: Any,
    address: str,
    *,
    observer: tuple[float, float, float] | None = None,
    categories: Any = None,
    workers: int | None = None,
    **settings: Any,
) -> Report:
    """The suite of the plan in ``folder`` (module doc) with one Dask task per category on the
    scheduler at ``address`` or, for ``"local"``, on ``workers`` local processes; ``settings``:
    the other arguments of ``robustness.suite.robustness``."""
    from .driver import close_local, connect, local_client

    wanted = check_categories(categories)
    plan_controller(folder, observer)  # a folder that holds no plan fails here, before the cluster
    start = time.perf_counter()
    cluster, client = local_client(workers) if address == "local" else (None, connect(address))
    try:
        futures = [
            client.submit(category_report, str(Path(folder).resolve()), c, observer, settings, pure=False)
            for c in wanted
        ]
        reports = client.gather(futures)
    finally:
        if cluster is not None:
            close_local(cluster, client)
        else:
            client.close()
    return merge_reports(list(reports), time.perf_counter() - start)
