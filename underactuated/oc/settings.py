"""The settings of the optimal-control polish and its one dependency: ``PolishSettings`` (weights,
tolerances and budgets, validated on construction) and ``require_crocoddyl``, the import of
crocoddyl after checking it runs with this Pinocchio (known version pairs, else a probe in a child
process). Needs no crocoddyl to import; the problem and the solver are in ``problem`` and ``solve``.
"""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import dataclass
from importlib import util
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import PolishError, PolishUnavailable
from ..versions import dist_version

#: How to install the pins below: the ``[oc]`` extra from a source checkout (the distribution is not
#: on the package index), or the extra's three pins themselves (pyproject.toml's ``oc``).
INSTALL_HINT = (
    'python3 -m pip install ".[oc]" in a source checkout of underactuated, or python3 -m pip install '
    "crocoddyl==3.2.1 pin==4.0.0 libpinocchio==4.0.0 (crocoddyl's wheel and the Pinocchio it is built for)"
)
#: crocoddyl version -> the Pinocchio versions its wheel is known to run with (others crash).
KNOWN_GOOD = {"3.2.1": ("4.0.0",)}


# ---------------------------------------------------------------------------------- the dependency
_checked: Any = None


_PROBE = """
import numpy as np, pinocchio as pin, crocoddyl
m = pin.buildSampleModelManipulator()
s = crocoddyl.StateMultibody(m)
a = crocoddyl.ActuationModelFull(s)
c = crocoddyl.CostModelSum(s, a.nu)
c.addCost("p", crocoddyl.CostModelResidual(s, crocoddyl.ResidualModelFrameTranslation(s, m.nframes - 1,
          np.zeros(3), a.nu)), 1.0)
d = crocoddyl.DifferentialActionModelFreeFwdDynamics(s, a, c)
dd = d.createData()
x = np.concatenate([pin.neutral(m), np.zeros(m.nv)])
d.calc(dd, x, np.zeros(a.nu)); d.calcDiff(dd, x, np.zeros(a.nu))
"""


def require_crocoddyl() -> Any:
    """Import crocoddyl after checking it runs with this Pinocchio; return the module.

    A crocoddyl version of ``KNOWN_GOOD`` is checked against ``pinocchio.__version__`` without
    importing it; another version is imported only after a probe in a child process (frame
    residuals, dynamics and derivatives) finished cleanly. The answer is cached.

    Raises:
        PolishUnavailable: crocoddyl is missing, or does not run with this Pinocchio (the
            message gives the versions and ``INSTALL_HINT``).
    """
    global _checked
    if _checked is not None:
        if isinstance(_checked, PolishUnavailable):
            raise _checked
        return _checked
    pin_version = str(pin.__version__)
    croc_version = dist_version("crocoddyl") or dist_version("libcrocoddyl")
    problem = None
    if util.find_spec("crocoddyl") is None:
        problem = f"crocoddyl is not installed (the optimal-control polish needs it); install it with: {INSTALL_HINT}"
    elif croc_version in KNOWN_GOOD and pin_version not in KNOWN_GOOD[croc_version]:
        problem = (
            f"crocoddyl {croc_version} does not run with Pinocchio {pin_version} (its wheel is built for "
            f"Pinocchio {', '.join(KNOWN_GOOD[croc_version])}; mixing them crashes); install the matching "
            f"pair with: {INSTALL_HINT}"
        )
    elif croc_version not in KNOWN_GOOD:
        probe = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=300)
        if probe.returncode != 0:
            lines = probe.stderr.strip().splitlines()
            why = (
                lines[-1]
                if lines
                else (
                    f"killed by signal {-probe.returncode}"
                    if probe.returncode < 0
                    else f"exit status {probe.returncode}"
                )
            )
            problem = (
                f"crocoddyl {croc_version or '(unknown version)'} fails a check with Pinocchio {pin_version} "
                f"({why}); install the tested pair with: {INSTALL_HINT}"
            )
    if problem is not None:
        _checked = PolishUnavailable(problem)
        raise _checked
    import crocoddyl

    _checked = crocoddyl
    return crocoddyl


# ---------------------------------------------------------------------------------- settings
#: The bounds of the size-like settings (each stage, iteration, replay step and clearance point
#: costs time and memory; these are far beyond what a polish needs, and refuse a typo such as
#: ``substeps = 1e9`` before any work): continuation stages (``terminal_weights`` entries),
#: FDDP iterations per stage, iterations between cost comparisons, line-search step lengths,
#: replay sub-steps, and the smallest clearance point spacing, m (the points per link grow as
#: length / spacing; ``problem.MAX_CLEARANCE_POINTS`` bounds their total).
MAX_STAGES = 20
MAX_ITERATIONS = 100_000
MAX_COST_WINDOW = 10_000
MAX_LINE_SEARCH = 30
MAX_SUBSTEPS = 100
MIN_POINT_SPACING = 1e-3
#: Largest ``limit_buffer``, rad and rad/s (a buffer that wide would shut most joints' range).
MAX_LIMIT_BUFFER = 1.0


@dataclass(frozen=True)
class PolishSettings:
    """Weights, tolerances and budgets of ``polish`` (SI units; costs as in the ``oc`` package doc).

    Attributes:
        terminal_weights: weights w of the terminal goal cost w ½‖x_N − x_goal‖², one solve
            per entry, in order (continuation), each > 0; 1 to ``MAX_STAGES`` entries.
        control_weight: weight of ½‖u‖² per second, (N m)⁻².
        state_weight: weight of ½‖x − x_goal‖² per second; None: 1e-2 for rest-to-rest tasks,
            1e-3 for tasks with a tip path (there the pull toward the goal works against the
            path: at 1e-2 the paper's tracking task ended 1e-4 m off the line with 3.6 N m peak
            torque, at 1e-3 9e-6 m with 1.3 N m). At 1e-3 the obstacle task's cost fell by about
            0.25 % per 10 iterations for 600 iterations on some seeds (FDDP creeping along the
            trade between this term and the control cost while the clearance barrier is active);
            at 1e-2 those seeds converged in 120–220 iterations.
        clearance_weight: weight of the clearance barrier per second, m⁻².
        path_weight: weight of ½ (tip–path distance)² per second in the last stage (tracking
            tasks), m⁻².
        path_ramp: the first stage's path weight as a fraction of ``path_weight`` (geometric in
            between; in (0, 1], 1: constant). Starting lower lets FDDP close the warm start's
            gaps in far fewer iterations.
        point_spacing: largest spacing s of the clearance points along a link, m (at least
            ``MIN_POINT_SPACING``).
        clearance_margin: required link–obstacle clearance, m (None: the scenario's).
        clearance_buffer: added to the margin inside the problem, m (≥ 0).
        limit_weight: weight of the joint-limit barrier per second (a scenario with ``limits``):
            ½‖the state's excess over [lower + b, upper − b] and [−velocity + b, velocity − b]‖²,
            b = ``limit_buffer``; (rad, rad/s)⁻².
        limit_buffer: how far inside the joint limits the barrier starts, rad and rad/s (≥ 0;
            the barrier is a quadratic penalty, so the optimum sits a little beyond where it
            starts).
        max_iterations: FDDP iterations per continuation stage (1 to ``MAX_ITERATIONS``).
        stop_tolerance: FDDP's own stopping threshold on Σ_k ‖Q_u,k‖² (``solver.th_stop``).
        cost_tolerance: a stage also ends, converged, when its cost fell by less than this
            fraction over the last ``cost_window`` iterations with the dynamics gaps closed
            (0: FDDP's criterion only). Past the first few iterations FDDP (Gauss–Newton, no
            second-order dynamics) creeps along the shallow valley of the small regularisation
            costs; the end state and clearance no longer change there.
        cost_window: iterations between two cost comparisons (1 to ``MAX_COST_WINDOW``).
        init_reg: FDDP's initial regularisation (later chunks start from the last one).
        line_search: FDDP's trial step lengths, decreasing from 1 (``solver.alphas``; at most
            ``MAX_LINE_SEARCH``).
        reg_raise_below: FDDP raises its regularisation after a step no longer than this
            (``solver.th_stepInc``; it lowers it after one longer than 0.5). With crocoddyl's
            own ten halvings (down to 2⁻⁹) and 0.01, the obstacle task alternated a full step with
            a rejected search of ten trial rollouts while the regularisation bounced between two
            values; four halvings and 0.2 keep it where steps of 1/4–1/2 are accepted.
        substeps: the second replay integrates with dt / substeps (2 to ``MAX_SUBSTEPS``).
    """

    terminal_weights: tuple[float, ...] = (1e2, 1e4, 1e6)
    control_weight: float = 1e-2
    state_weight: float | None = None
    clearance_weight: float = 1e5
    path_weight: float = 1e6
    path_ramp: float = 1e-2
    point_spacing: float = 0.05
    clearance_margin: float | None = None
    clearance_buffer: float = 1e-3
    limit_weight: float = 1e5
    limit_buffer: float = 1e-3
    max_iterations: int = 200
    stop_tolerance: float = 1e-9
    cost_tolerance: float = 1e-3
    cost_window: int = 10
    init_reg: float = 1e-9
    line_search: tuple[float, ...] = (1.0, 0.5, 0.25, 0.125)
    reg_raise_below: float = 0.2
    substeps: int = 10

    def __post_init__(self) -> None:
        try:
            weights = tuple(float(w) for w in np.atleast_1d(np.asarray(self.terminal_weights, dtype=float)))
        except (TypeError, ValueError) as exc:
            raise PolishError(f"PolishSettings.terminal_weights = {self.terminal_weights!r}: numbers > 0") from exc
        object.__setattr__(self, "terminal_weights", weights)
        if not weights or not all(math.isfinite(w) and w > 0 for w in weights):
            raise PolishError(f"PolishSettings.terminal_weights = {list(weights)}: one or more finite weights > 0")
        if len(weights) > MAX_STAGES:
            raise PolishError(
                f"PolishSettings.terminal_weights has {len(weights)} weights: 1 to {MAX_STAGES} "
                "(one continuation stage each; MAX_STAGES)"
            )
        for key in (
            "control_weight",
            "state_weight",
            "clearance_weight",
            "limit_weight",
            "path_weight",
            "path_ramp",
            "point_spacing",
            "stop_tolerance",
            "init_reg",
        ):
            value = getattr(self, key)
            if value is None and key == "state_weight":  # None: the task's default (state_weight_for)
                continue
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not (math.isfinite(value) and value > 0)
            ):
                raise PolishError(f"PolishSettings.{key} = {value!r}: must be a finite number > 0")
        for key in ("clearance_margin", "clearance_buffer", "limit_buffer", "cost_tolerance"):
            value = getattr(self, key)
            if value is None and key == "clearance_margin":
                continue
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not (math.isfinite(value) and value >= 0)
            ):
                raise PolishError(f"PolishSettings.{key} = {value!r}: must be a finite number >= 0")
        try:
            steps = tuple(float(a) for a in np.atleast_1d(np.asarray(self.line_search, dtype=float)))
        except (TypeError, ValueError) as exc:
            raise PolishError(f"PolishSettings.line_search = {self.line_search!r}: step lengths in (0, 1]") from exc
        object.__setattr__(self, "line_search", steps)
        if not steps or steps[0] != 1.0 or not all(0 < b < a for a, b in zip(steps, steps[1:])):
            raise PolishError(
                f"PolishSettings.line_search = {list(steps)}: decreasing step lengths in (0, 1], the first 1"
            )
        if len(steps) > MAX_LINE_SEARCH:
            raise PolishError(
                f"PolishSettings.line_search has {len(steps)} step lengths: 1 to {MAX_LINE_SEARCH} (MAX_LINE_SEARCH)"
            )
        if not (isinstance(self.reg_raise_below, (int, float)) and 0 < self.reg_raise_below < 0.5):
            raise PolishError(
                f"PolishSettings.reg_raise_below = {self.reg_raise_below!r}: a step length in (0, 0.5) "
                "(FDDP lowers the regularisation above 0.5)"
            )
        if self.limit_buffer > MAX_LIMIT_BUFFER:
            raise PolishError(
                f"PolishSettings.limit_buffer = {self.limit_buffer!r}: at most {MAX_LIMIT_BUFFER:g} rad, rad/s "
                "(MAX_LIMIT_BUFFER)"
            )
        if self.path_ramp > 1:
            raise PolishError(f"PolishSettings.path_ramp = {self.path_ramp!r}: a fraction in (0, 1]")
        if self.point_spacing < MIN_POINT_SPACING:
            raise PolishError(
                f"PolishSettings.point_spacing = {self.point_spacing!r}: at least {MIN_POINT_SPACING:g} m "
                "(MIN_POINT_SPACING; the clearance points per link grow as length / spacing)"
            )
        for key, low, high, name in (
            ("max_iterations", 1, MAX_ITERATIONS, "MAX_ITERATIONS"),
            ("cost_window", 1, MAX_COST_WINDOW, "MAX_COST_WINDOW"),
            ("substeps", 2, MAX_SUBSTEPS, "MAX_SUBSTEPS"),
        ):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise PolishError(f"PolishSettings.{key} = {value!r}: must be an integer >= {low}")
            if value > high:
                raise PolishError(f"PolishSettings.{key} = {value!r}: must be an integer from {low} to {high} ({name})")

    def state_weight_for(self, has_path: bool) -> float:
        """The state regularisation weight of a task with (or without) a tip path."""
        if self.state_weight is not None:
            return float(self.state_weight)
        return 1e-3 if has_path else 1e-2

    @property
    def path_weights(self) -> tuple[float, ...]:
        """The path weight of each continuation stage (``path_ramp`` up to ``path_weight``)."""
        k = len(self.terminal_weights)
        return tuple(
            self.path_weight * self.path_ramp ** (1 - i / (k - 1)) if k > 1 else self.path_weight for i in range(k)
        )
