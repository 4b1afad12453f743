"""The scenario key ``limits``: joint position and velocity limits the search and the polish enforce.

- absent or None: none enforced (the default, and the paper's: position limits are metadata).
- ``"urdf"``: the URDF's ``<limit lower upper velocity>`` of every joint, as Pinocchio read them
  (``model.lowerPositionLimit``, ``upperPositionLimit``, ``velocityLimit``); a non-finite or absurd
  value (``|x| >= URDF_NONE``) is no limit.
- a table ``{lower = [...], upper = [...], velocity = [...]}`` (any subset; n entries each; rad and
  rad/s; ``inf`` (or ``-inf``; null in JSON) means no limit for that joint).

``check_limits`` validates the value without a robot (``ScenarioConfig``); ``LimitsTable`` is a
table as a frozen record; ``resolve_limits`` gives the ``sim.task.JointLimits`` of an arm (the
number of entries, and the start and goal within the limits, checked there, before any rollout).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ScenarioError, did_you_mean
from ..sim.task import JointLimits

#: The keys of a ``limits`` table.
LIMIT_KEYS = ("lower", "upper", "velocity")
#: A URDF limit at or beyond this magnitude is no limit (Pinocchio's "unbounded" is ~1.8e308).
URDF_NONE = 1e10
#: Largest finite limit accepted in a table, rad or rad/s (``config.STATE_MAX``'s bound).
LIMIT_MAX = 1e4
#: What ``limits`` may be, for the errors.
ALLOWED = (
    "allowed: absent (none), 'urdf' (the URDF's position and velocity limits), or a table "
    "{lower = [...], upper = [...], velocity = [...]} (any subset, one entry per joint, rad and rad/s; inf: none)"
)


@dataclass(frozen=True)
class LimitsTable:
    """A ``limits`` table: per joint ``lower``, ``upper`` (rad) and ``velocity`` (rad/s), each a
    tuple of floats (±inf: no limit for that joint) or None (no limit of that kind)."""

    lower: tuple[float, ...] | None = None
    upper: tuple[float, ...] | None = None
    velocity: tuple[float, ...] | None = None

    def to_dict(self) -> dict[str, list[float | None]]:
        """The table as plain data, JSON-safe: no limit as null (``check_limits`` reads it back)."""
        return {
            k: [x if math.isfinite(x) else None for x in v] for k in LIMIT_KEYS if (v := getattr(self, k)) is not None
        }

    @property
    def sizes(self) -> set[int]:
        return {len(v) for k in LIMIT_KEYS if (v := getattr(self, k)) is not None}


def _entries(key: str, value: Any) -> tuple[float, ...]:
    """One list of a table as floats (inf for none), or a one-line ScenarioError naming the value."""
    where = f"limits.{key}"
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (list, tuple)):
        raise ScenarioError(f"{where} = {value!r}: must be a list of numbers, one per joint ({ALLOWED})")
    out = []
    for x in value:
        if x is None:
            out.append(math.inf)
            continue
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise ScenarioError(f"{where} has the entry {x!r}: each must be a number (rad, rad/s) or inf (none)")
        try:
            f = float(x)
        except OverflowError:  # an integer beyond any float: refused as out of bounds below
            f = 2 * LIMIT_MAX
        if math.isnan(f):
            raise ScenarioError(f"{where} has the entry nan: each must be a number (rad, rad/s) or inf (none)")
        if math.isinf(f):
            out.append(math.inf)
            continue
        if abs(f) > LIMIT_MAX:
            raise ScenarioError(
                f"{where} has the entry {x!r}: each finite limit must be within ±{LIMIT_MAX:g} (rad, rad/s), "
                "or inf for none"
            )
        if key == "velocity" and f <= 0:
            raise ScenarioError(f"{where} has the entry {x!r}: a velocity limit must be > 0 rad/s (or inf for none)")
        out.append(f)
    if not out:
        raise ScenarioError(f"{where} is empty: give one entry per joint, or leave {key} out")
    return tuple(out)


def check_limits(value: Any) -> str | LimitsTable | None:
    """The ``limits`` setting as stored by ``ScenarioConfig``: None, ``"urdf"`` or a ``LimitsTable``
    (checked without a robot: types, signs, lower ≤ upper, equal lengths)."""
    if value is None or isinstance(value, LimitsTable) and not value.sizes:
        return None
    if isinstance(value, str):
        if value != "urdf":
            raise ScenarioError(f"limits = {value!r}; {ALLOWED}")
        return value
    if isinstance(value, LimitsTable):
        value = value.to_dict()
    if not isinstance(value, Mapping):
        raise ScenarioError(f"limits = {value!r:.80}; {ALLOWED}")
    unknown = sorted(str(k) for k in set(value) - set(LIMIT_KEYS))
    if unknown:
        raise ScenarioError(
            f"unknown limits keys {unknown}; allowed: {list(LIMIT_KEYS)}{did_you_mean(unknown, LIMIT_KEYS)}"
        )
    if not value:
        raise ScenarioError("limits = {} is an empty table: give lower, upper or velocity, or leave limits out")
    table = LimitsTable(**{k: _entries(k, value[k]) for k in LIMIT_KEYS if k in value})
    if len(table.sizes) > 1:
        sizes = ", ".join(f"{k} {len(v)}" for k in LIMIT_KEYS if (v := getattr(table, k)) is not None)
        raise ScenarioError(f"limits: the lists have different lengths ({sizes}); each needs one entry per joint")
    if table.lower is not None and table.upper is not None:
        for j, (lo, hi) in enumerate(zip(table.lower, table.upper)):
            if math.isfinite(lo) and math.isfinite(hi) and lo > hi:
                raise ScenarioError(f"limits: joint {j} has lower {lo:g} > upper {hi:g} rad; lower must be <= upper")
    return table


def _none(a: np.ndarray, fill: float) -> np.ndarray:
    """Non-finite or absurd URDF limits as ``fill`` (no limit)."""
    a = np.asarray(a, dtype=float).copy()
    a[~np.isfinite(a) | (np.abs(a) >= URDF_NONE)] = fill
    return a


def resolve_limits(value: str | LimitsTable | None, arm: Any, x0: Any, goal: Any) -> JointLimits | None:
    """The ``JointLimits`` that ``value`` (``check_limits``'s) gives for ``arm``, or None; a one-line
    ScenarioError when a table does not have n entries per list, or the start or goal state ``x0``,
    ``goal (2n,)`` is outside the limits (every rollout would then be infeasible)."""
    if value is None:
        return None
    n = arm.n
    if value == "urdf":
        m = arm.model
        lower = _none(m.lowerPositionLimit, -math.inf)
        upper = _none(m.upperPositionLimit, math.inf)
        velocity = _none(m.velocityLimit, math.inf)
        velocity[velocity < 0] = math.inf  # (Pinocchio never gives one; a URDF's negative value is none)
        if np.any(lower > upper):  # a URDF read by Pinocchio with lower > upper: name the joint
            j = int(np.argmax(lower > upper))
            raise ScenarioError(
                f"limits = 'urdf': joint {arm.joint_names[j]!r} has lower {lower[j]:g} > upper {upper[j]:g} rad"
            )
    else:
        assert isinstance(value, LimitsTable)
        for key in LIMIT_KEYS:
            entries = getattr(value, key)
            if entries is not None and len(entries) != n:
                raise ScenarioError(
                    f"limits.{key} has {len(entries)} entries; the {n}-joint arm {arm.name} needs n = {n} "
                    "(one per joint)"
                )
        none = (math.inf,) * n
        lower = np.array(value.lower if value.lower is not None else none, dtype=float)
        lower[np.isinf(lower)] = -math.inf  # inf (none) in a table: no lower limit
        upper = np.array(value.upper if value.upper is not None else none, dtype=float)
        upper[np.isinf(upper)] = math.inf
        velocity = np.array(value.velocity if value.velocity is not None else none, dtype=float)
    limits = JointLimits(lower, upper, velocity)
    for key, state in (("x0", x0), ("goal", goal)):
        s = np.asarray(state, dtype=float)
        q, v = s[:n], s[n:]
        outside = [
            f"{arm.joint_names[j]} q = {q[j]:g} rad not in [{lower[j]:g}, {upper[j]:g}]"
            for j in range(n)
            if not lower[j] <= q[j] <= upper[j]
        ] + [
            f"{arm.joint_names[j]} |q̇| = {abs(v[j]):g} rad/s > {velocity[j]:g}"
            for j in range(n)
            if abs(v[j]) > velocity[j]
        ]
        if outside:
            raise ScenarioError(
                f"{key} is outside the joint limits (limits = {_describe(value)}): {'; '.join(outside)}; "
                "every rollout would be infeasible"
            )
    return limits


def _describe(value: str | LimitsTable) -> str:
    return repr(value) if isinstance(value, str) else str(value.to_dict())
