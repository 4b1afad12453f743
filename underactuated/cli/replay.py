"""``underactuated replay RUN_DIR [--engine mujoco] [--dt DT] [--hold SECONDS]``: a run's plan
(or, for a ``polished/`` folder, its polish) as a controller, closed in the toolkit's simulator
and (``--engine mujoco``) in MuJoCo compiling the run's own ``robot.urdf``, their figures side by
side (``plant.replay``)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, list):
        return "[" + ", ".join(_cell(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else str(value)
    return str(value)


ROWS = (
    ("final_error", "final error at T (rad)"),
    ("final_velocity_max", "final velocity max at T (rad/s)"),
    ("min_clearance", "min clearance (m)"),
    ("max_path_deviation", "max path deviation (m)"),
    ("peak_torque", "peak torque over [0, T] (N m)"),
    ("E", "E"),
    ("held_error", "error at the end of the hold (rad)"),
    ("held_velocity_max", "velocity max at the end of the hold (rad/s)"),
    ("peak_torque_all", "peak torque, hold included (N m)"),
    ("torque_within_limit", "torque within its limit"),
    ("diverged", "diverged"),
)


def cmd_replay(args: argparse.Namespace) -> int:
    """Print the replay's figures per engine (and their difference); ``--json FILE`` writes them."""
    from ..plant.replay import replay_run
    from ..results import load_result
    from ..rundir import check_not_run_file, check_outside_run_files

    if args.json is not None:
        check_outside_run_files(args.run_dir, args.json)
        check_not_run_file(args.json, "replay --json file")
    plan = None
    if (Path(args.run_dir) / "polish.json").exists():  # a polished folder: its feedback controller
        from ..oc.files import load_plan

        result, plan = load_plan(args.run_dir)
    else:
        result = load_result(args.run_dir)
    out = replay_run(result, polished=plan, engine=args.engine, dt=args.dt, hold=args.hold, integrator=args.integrator)
    engines = [e for e in ("toolkit", "mujoco") if e in out]
    head = ["", *engines] + (["difference"] if "difference" in out else [])
    rows = [head]
    for key, label in ROWS:
        row = [label, *(_cell(out[e].get(key)) for e in engines)]
        if "difference" in out:
            row.append(_cell(out["difference"].get(key)))
        rows.append(row)
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    print(f"replay of {args.run_dir} ({out['settings']['controller']}, hold {args.hold:g} s)")
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())
    if args.json is not None:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(out, f, indent=2, allow_nan=False, default=str)
            f.write("\n")
        print(f"wrote {args.json}")
    return 0
