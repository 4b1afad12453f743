"""``trajectory.csv``: a run's trajectory as CSV, for tools that do not read npz, in two layouts
(the toolkit's, by joint name with units; double_pendulum's, by joint order)."""

from __future__ import annotations

import csv
import io
from typing import Any

import numpy as np

from .exceptions import UnderactuatedError
from .robot.model import Arm
from .sim.simulate import Trajectory

#: The layouts of ``trajectory.csv``: ``"toolkit"`` (columns by joint name with units, the active
#: PSC, the tip) and ``"double_pendulum"`` (``time, pos1.., vel1.., tau1..``: the layout that
#: double_pendulum's ``save_trajectory`` writes and its ``load_trajectory`` reads, by joint order).
CSV_LAYOUTS = ("toolkit", "double_pendulum")


def check_csv_layout(layout: Any) -> str:
    """``layout`` if it is one of ``CSV_LAYOUTS``, else an UnderactuatedError naming them."""
    if layout not in CSV_LAYOUTS:
        raise UnderactuatedError(f"csv_layout = {layout!r}; allowed: {', '.join(CSV_LAYOUTS)}")
    return str(layout)


def trajectory_csv(tr: Trajectory, arm: Arm, layout: str = "toolkit") -> bytes:
    """The trajectory ``tr`` of ``arm`` as CSV for tools that do not read npz, one row per sample: in the
    ``"toolkit"`` layout time, joint positions, velocities and torques by joint name, the active
    PSC, the tip position; in the ``"double_pendulum"`` layout ``time, pos1..posn, vel1..veln,
    tau1..taun`` (s, rad, rad/s, N m; joints in the arm's order, passive ones at zero torque)."""
    if layout == "double_pendulum":
        n = arm.n
        header = ["time"] + [f"{k}{i + 1}" for k in ("pos", "vel", "tau") for i in range(n)]
        rows = np.hstack([tr.t[:, None], tr.q, tr.v, tr.tau])
        text = ",".join(header) + "\n" + "".join(",".join(repr(float(x)) for x in r) + "\n" for r in rows)
        return text.encode()
    names = arm.joint_names
    cols = ["t [s]"] + [f"q {j} [rad]" for j in names] + [f"v {j} [rad/s]" for j in names]
    cols += [f"tau {j} [N m]" for j in names] + ["psc"]
    if tr.tip is not None:  # plane coordinates for a planar arm, world ones for a spatial one
        frame = "plane" if arm.planar else "world"
        cols += [f"tip {a} ({frame}) [m]" for a in "xyz"[: tr.tip.shape[1]]]
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    out.writerow(cols)
    values = np.hstack([tr.t[:, None], tr.q, tr.v, tr.tau])
    for i in range(len(tr.t)):
        row = [repr(float(x)) for x in values[i]] + [str(int(tr.active[i]))]
        if tr.tip is not None:
            row += [repr(float(x)) for x in tr.tip[i]]
        out.writerow(row)
    return buf.getvalue().encode()
