"""``underactuated robustness RUN_DIR [--levels N] [--reps R] [--seed S] [--engine kernel|pinocchio]
[--categories a,b] [--perturbation-runs K] [--final-tolerance X] [--rest-tolerance Y] [--duration S]
[--observer [ALPHA,BETA,GAMMA]] [--scheduler ADDRESS|local] [--out DIR] [--json]``: a run's plan
(its switching controller with the hold, or for a polished folder its feedback controller;
``--observer``: behind a ``control.Observer``) through double_pendulum's robustness benchmark
(``robustness.suite``; ``--scheduler``: one Dask task per category, ``sweep.robustness``);
writes ``robustness.json``, ``.csv`` and ``.png`` to ``RUN_DIR/robustness``."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path

from ..robustness.categories import CATEGORIES


def whole(low: int) -> Callable[[str], int]:
    """An argparse type: a whole number >= ``low``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"{value} is below {low}: give a whole number >= {low}")
        return value

    return parse


def positive(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r}: give a finite number > 0")
    return value


def category_list(text: str) -> list[str]:
    """An argparse type: comma-separated names of ``CATEGORIES``."""
    names = [c.strip() for c in text.split(",") if c.strip()]
    bad = [c for c in names if c not in CATEGORIES]
    if bad or not names or len(set(names)) != len(names):
        what = f"unknown {', '.join(map(repr, bad))}" if bad else f"{text!r} names none or one twice"
        raise argparse.ArgumentTypeError(f"{what}; choose from {','.join(CATEGORIES)}")
    return names


def observer_gains(text: str) -> tuple[float, float, float]:
    """An argparse type: ``ALPHA,BETA,GAMMA`` of ``control.Observer``."""
    parts = [p.strip() for p in text.split(",")]
    try:
        gains = tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give three numbers ALPHA,BETA,GAMMA, e.g. 1,1,0") from None
    if len(gains) != 3:
        raise argparse.ArgumentTypeError(f"{text!r}: give three numbers ALPHA,BETA,GAMMA, e.g. 1,1,0")
    from ..control.observer import Observer
    from ..exceptions import SimulationError

    try:
        Observer(1.0, *gains)
    except SimulationError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return gains[0], gains[1], gains[2]


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``robustness`` on the subcommands ``sub``."""
    p = sub.add_parser(
        "robustness",
        help="score a saved plan (or its polish) with double_pendulum's robustness benchmark: model changes, "
        "noise, actuator response, delay and pushes",
    )
    p.add_argument("run_dir", help="a run directory written by 'run', or its polished/ folder")
    p.add_argument("--levels", type=whole(2), default=21, help="grid points per category")
    p.add_argument("--reps", type=whole(1), default=10, help="runs per level of the noise categories")
    p.add_argument("--seed", type=whole(0), default=0, help="seed of the common random numbers")
    p.add_argument("--engine", choices=("kernel", "pinocchio"), default="kernel", help="the simulator of the runs")
    p.add_argument(
        "--categories", type=category_list, default=None, help=f"comma list of {','.join(CATEGORIES)} (default: all)"
    )
    p.add_argument("--perturbation-runs", type=whole(1), default=50, help="runs of the perturbation category")
    p.add_argument("--final-tolerance", type=positive, default=None, help="rad (default: the scenario's, else 0.35)")
    p.add_argument("--rest-tolerance", type=positive, default=None, help="rad/s (default: the scenario's, else 1.0)")
    p.add_argument(
        "--duration", type=positive, default=None, metavar="SECONDS", help="horizon, a multiple of dt (default: T)"
    )
    p.add_argument("--threads", type=whole(1), default=None, help="threads of the kernel engine (default: its own)")
    p.add_argument(
        "--observer",
        nargs="?",
        const="1,1,0",
        default=None,
        type=observer_gains,
        metavar="ALPHA,BETA,GAMMA",
        help="put control.Observer in front of the controller (default gains 1,1,0: the angles' backward "
        "difference as the velocity); the files then go to RUN_DIR/robustness-observer",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run one Dask task per category on the scheduler at ADDRESS (tcp://HOST:PORT), or 'local' for an "
        "embedded LocalCluster (the [sweep] extra); the workers read RUN_DIR",
    )
    p.add_argument("--workers", type=whole(1), default=None, help="processes of --scheduler local (default: cores)")
    p.add_argument("--out", default=None, help="output folder (default: RUN_DIR/robustness)")
    p.add_argument("--json", action="store_true", help="print one JSON object (scores, counts, files) instead")
    p.set_defaults(func=cmd_robustness)
    return p


def cmd_robustness(args: argparse.Namespace) -> int:
    """Run the suite on the folder's controller, write its files, print the scores."""
    from ..robustness.files import write_report
    from ..robustness.suite import robustness

    folder = Path(args.run_dir)
    settings = {
        "levels": args.levels,
        "reps": args.reps,
        "perturbation_runs": args.perturbation_runs,
        "seed": args.seed,
        "engine": args.engine,
        "final_tolerance": args.final_tolerance,
        "rest_tolerance": args.rest_tolerance,
        "duration": args.duration,
        "threads": args.threads,
    }
    out = folder / "robustness" if args.out is None else Path(args.out)
    if args.observer is not None and args.out is None:
        out = folder / "robustness-observer"
    if args.scheduler is not None:  # one Dask task per category (sweep.robustness)
        from ..sweep.robustness import robustness_on_dask

        report = robustness_on_dask(
            folder,
            args.scheduler,
            observer=args.observer,
            categories=args.categories,
            workers=args.workers,
            **settings,
        )
    else:
        from ..sweep.robustness import plan_controller

        scenario, controller = plan_controller(folder, args.observer)
        report = robustness(scenario, controller, categories=args.categories, **settings)
    written = write_report(report, out)
    counts = report.counts()
    if args.json:
        doc = {
            "scores": report.scores,
            "overall": report.overall,
            "counts": counts,
            "refused_runs": report.settings["refused_runs"],
            "engine": report.engine,
            "wall_time": report.wall_time,
            "files": {k: str(v) for k, v in written.items()},
        }
        print(json.dumps(doc, allow_nan=False))
        return 0
    s = report.settings
    print(
        f"robustness of {folder} ({s['controller']}, {report.engine}, {s['duration']:g} s at dt {s['dt']:g} s, "
        f"seed {s['seed']})"
    )
    print(
        f"success: final error < {s['final_tolerance']:g} rad ({s['final_tolerance_from']}), "
        f"final velocity < {s['rest_tolerance']:g} rad/s ({s['rest_tolerance_from']})"
    )
    rows = [("category", "score", "runs")] + [(c, f"{v:.3f}", str(counts[c])) for c, v in report.scores.items()]
    rows.append(("overall", f"{report.overall:.3f}", str(sum(counts.values()))))
    widths = [max(len(r[i]) for r in rows) for i in range(3)]
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())
    if s["refused_runs"]:
        print(f"{s['refused_runs']} model runs refused by the plant (counted as failures; see robustness.json)")
    print(f"wall time {report.wall_time:.1f} s; wrote {', '.join(str(p) for p in written.values())}")
    return 0
