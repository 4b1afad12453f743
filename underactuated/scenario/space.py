"""The search space: a PSC sequence of K integer genes and, beside it, real genes for the PD
gains and the switching instants, decoded into a ``task.Schedule`` for the engines.

The ``[search]`` table of a scenario (``SearchSettings``) chooses them:

- ``gains``: ``"fixed"`` (the scenario's kp, kv: the paper's), ``"global"`` (one kp and one kv
  scale per joint, 2n genes) or ``"per-psc"`` (a kp and a kv scale per PSC and regulated joint,
  2·C·m genes). Scales are log-coded between ``gain_range`` = (lo, hi) times the scenario's gains:
  gene u ∈ [0, 1] gives lo·(hi/lo)^u.
- ``durations``: ``"equal"`` (K equal segments: the paper's) or ``"free"`` (K genes u ∈ [0, 1]
  give weights w = 1/(r − 1) + u with r = ``duration_ratio`` (default 5: w = 1/4 + u), so
  segments are at most r times longer than the shortest before the floor; the durations are
  ``min_duration`` plus a share w_k / Σw of the rest of T, rounded to whole steps, so switching
  happens on step boundaries and no segment is shorter than the floor).

Real genes are normalised to [0, 1] (the GA's and CMA-ES's coordinates); ``u = 0.5`` is the
scenario's own gains (when the range is symmetric in log, e.g. 0.5×–2×) and equal weights.
A space with no real genes decodes to ``None``: the engines' paper path, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._repr import record_repr
from ..exceptions import ScenarioError
from ..sim.task import Schedule, Task
from .robust import RobustSettings, robust_settings

GAIN_MODES = ("fixed", "global", "per-psc")
DURATION_MODES = ("equal", "free")
STAGES = ("ga", "cmaes", "refine")
#: Stage names of earlier releases, still accepted in ``search.stages`` and read as the new name.
STAGE_ALIASES = {"polish": "refine"}
#: ``[search]`` keys of earlier releases, still accepted and read as the new key.
SEARCH_KEY_ALIASES = {"polish_rounds": "refine_rounds"}


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"search.{key} = {value!r}: must be a finite number")
    return float(value)


#: Upper bounds of the ``[search]`` settings (each refused beyond, naming the bound): the scale of
#: the gains (``gain_range``), the ratio of the longest segment to the shortest, the shortest
#: segment (s; ``MAX_STEPS`` steps of the longest dt), a CMA-ES stage's rollouts and
#: population, and the rounds of a refinement.
GAIN_SCALE_MAX = 1e3
DURATION_RATIO_MAX = 1e6
MIN_DURATION_MAX = 1e6
CMAES_ROLLOUTS_MAX = 10**9
CMAES_POPULATION_MAX = 10**6
REFINE_ROUNDS_MAX = 10**6


def _count(key: str, value: Any, low: int = 1, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ScenarioError(f"search.{key} = {value!r}: must be an integer >= {low}")
    if high is not None and value > high:
        raise ScenarioError(f"search.{key} = {value!r}: must be at most {high:,}")
    return int(value)


def _step(key: str, value: Any) -> float:
    x = _number(key, value)
    if not 0 < x <= 1:
        raise ScenarioError(f"search.{key} = {x}: must be in (0, 1] (normalised coordinates)")
    return x


def _per_stage(key: str, values: Any, n_stages: int, parse: Callable[[str, Any], Any]) -> tuple[Any, ...]:
    """``values`` (one value or a list) parsed by ``parse``: one value for every stage, or one
    per stage (``n_stages`` of them)."""
    values = tuple(values) if isinstance(values, (list, tuple)) else (values,)
    parsed = tuple(parse(key, x) for x in values)
    if len(parsed) not in (1, max(n_stages, 1)):
        raise ScenarioError(f"search.{key} = {list(parsed)}: one value or one per 'cmaes' stage ({n_stages})")
    return parsed


def _pick(values: tuple[Any, ...], k: int) -> Any:
    """The k-th stage's value of a ``_per_stage`` tuple (one value: every stage's)."""
    return values[min(k, len(values) - 1)]


@dataclass(frozen=True)
class SearchSettings:
    """The ``[search]`` table: the genes beside the sequence and the stages of the search.

    Attributes:
        gains: ``"fixed"`` | ``"global"`` | ``"per-psc"`` (module doc).
        gain_range: (lo, hi) bounds of the gain scales, 0 < lo < hi.
        durations: ``"equal"`` | ``"free"`` (module doc).
        min_duration: shortest segment, s (None: one time step dt); at most T / K.
        duration_ratio: r > 1, the longest segment's share over the shortest's (before the
            floor and the rounding to whole steps): weights w = 1/(r − 1) + u (module doc).
        stages: the stages in order, from ``"ga"`` (first, once), ``"cmaes"`` (CMA-ES on the real
            genes with the sequence fixed; needs real genes) and ``"refine"`` (best-improvement
            single-gene flips of the sequence with the real genes fixed).
        cmaes_rollouts: rollout budget of each ``"cmaes"`` stage in order (one value: all).
        cmaes_sigma: CMA-ES initial step in the normalised coordinates (0, 1], of each
            ``"cmaes"`` stage in order (one value: all); a later round that refines a refined
            row wants a smaller step than the first.
        cmaes_population: CMA-ES population (rows per generation, >= 4) of each ``"cmaes"``
            stage in order (one value: all); None: ``cma``'s default 4 + ⌊3 ln D⌋ for D real genes.
            Larger generations cost fewer of ``cma``'s updates per rollout and fill the kernel's
            threads better.
        refine_rounds: most rounds of a ``"refine"`` stage (each scores all K·(C−1) flips).
        repeat_if_improved: a ``"cmaes"`` stage after an earlier one runs only if a refinement has
            changed the sequence since that one ran, or if it starts with a smaller step
            (``cmaes_sigma``) than that one ("if it pays"); else it is recorded as skipped.
        robust: ``[search.robust]`` (``scenario.robust.RobustSettings``): score every candidate on
            plants drawn around the model; None: on the model alone.
        ga_reals: the GA searches the real genes too (mixed-variable); False: the GA searches the
            sequence alone with the scenario's gains and equal segments (the paper's path, with
            the compiled kernel's prefix reuse), and the later stages start from the neutral reals.

    The refinement stage was called ``"polish"``, and its key ``polish_rounds``, up to 0.1.0;
    both are still read as the new names (``STAGE_ALIASES``, ``SEARCH_KEY_ALIASES``). The
    optimal-control polish is ``underactuated.oc`` (``underactuated polish``).
    """

    gains: str = "fixed"
    gain_range: tuple[float, float] = (0.5, 4.0)
    durations: str = "equal"
    min_duration: float | None = None
    duration_ratio: float = 5.0
    stages: tuple[str, ...] = ("ga",)
    cmaes_rollouts: tuple[int, ...] = (20_000,)
    cmaes_sigma: tuple[float, ...] = (0.2,)
    cmaes_population: tuple[int, ...] | None = None
    refine_rounds: int = 10
    repeat_if_improved: bool = True
    ga_reals: bool = True
    robust: RobustSettings | None = None

    def __post_init__(self) -> None:
        put = lambda key, value: object.__setattr__(self, key, value)  # noqa: E731
        put("robust", robust_settings(self.robust))
        if self.gains not in GAIN_MODES:
            raise ScenarioError(f"search.gains = {self.gains!r}; allowed: {', '.join(GAIN_MODES)}")
        if self.durations not in DURATION_MODES:
            raise ScenarioError(f"search.durations = {self.durations!r}; allowed: {', '.join(DURATION_MODES)}")
        rng = self.gain_range
        if isinstance(rng, (str, bytes)) or not isinstance(rng, (list, tuple)) or len(rng) != 2:
            raise ScenarioError(f"search.gain_range = {rng!r}: must be [lo, hi]")
        lo, hi = (_number("gain_range", x) for x in rng)
        if not 0 < lo < hi:
            raise ScenarioError(f"search.gain_range = {list(rng)}: need 0 < lo < hi (scales of the scenario's gains)")
        if hi > GAIN_SCALE_MAX or lo < 1 / GAIN_SCALE_MAX:
            raise ScenarioError(
                f"search.gain_range = {list(rng)}: scales must be within [{1 / GAIN_SCALE_MAX:g}, {GAIN_SCALE_MAX:g}]"
            )
        put("gain_range", (lo, hi))
        if self.min_duration is not None:
            md = _number("min_duration", self.min_duration)
            if md <= 0 or md > MIN_DURATION_MAX:
                raise ScenarioError(f"search.min_duration = {md}: must be > 0 s and at most {MIN_DURATION_MAX:g} s")
            put("min_duration", md)
        ratio = _number("duration_ratio", self.duration_ratio)
        if not 1 < ratio <= DURATION_RATIO_MAX:
            raise ScenarioError(
                f"search.duration_ratio = {ratio}: must be > 1 and at most {DURATION_RATIO_MAX:g} (longest over "
                "shortest segment)"
            )
        put("duration_ratio", ratio)
        stages = self.stages
        if isinstance(stages, str) or not isinstance(stages, (list, tuple)) or not stages:
            raise ScenarioError(f"search.stages = {stages!r}: a list such as ['ga', 'cmaes', 'refine']")
        stages = tuple(stage_name(s) if isinstance(s, str) else s for s in stages)
        bad = [s for s in stages if s not in STAGES]
        if bad:
            raise ScenarioError(f"search.stages: unknown stage {bad[0]!r}; allowed: {', '.join(STAGES)}")
        if stages[0] != "ga" or list(stages).count("ga") != 1:
            raise ScenarioError(f"search.stages = {list(stages)}: the first stage, and only it, must be 'ga'")
        put("stages", tuple(stages))
        n_cma = self.stages.count("cmaes")
        put(
            "cmaes_rollouts",
            _per_stage(
                "cmaes_rollouts", self.cmaes_rollouts, n_cma, lambda key, x: _count(key, x, 1, CMAES_ROLLOUTS_MAX)
            ),
        )
        put("cmaes_sigma", _per_stage("cmaes_sigma", self.cmaes_sigma, n_cma, _step))
        if self.cmaes_population is not None:
            put(
                "cmaes_population",
                _per_stage(
                    "cmaes_population",
                    self.cmaes_population,
                    n_cma,
                    lambda key, x: _count(key, x, 4, CMAES_POPULATION_MAX),
                ),
            )
        put("refine_rounds", _count("refine_rounds", self.refine_rounds, 1, REFINE_ROUNDS_MAX))
        for key in ("repeat_if_improved", "ga_reals"):
            if not isinstance(getattr(self, key), bool):
                raise ScenarioError(f"search.{key} = {getattr(self, key)!r}: must be true or false")
        if "cmaes" in self.stages and self.gains == "fixed" and self.durations == "equal":
            raise ScenarioError(
                "search.stages has 'cmaes', which tunes real genes, but there are none: set "
                "search.gains ('global' or 'per-psc') or search.durations = 'free'"
            )

    def cmaes_budget(self, k: int) -> int:
        """The rollout budget of the k-th (0-based) ``"cmaes"`` stage."""
        return _pick(self.cmaes_rollouts, k)

    def cmaes_step(self, k: int) -> float:
        """The initial step of the k-th (0-based) ``"cmaes"`` stage."""
        return _pick(self.cmaes_sigma, k)

    def cmaes_popsize(self, k: int) -> int | None:
        """The population of the k-th (0-based) ``"cmaes"`` stage (None: ``cma``'s default)."""
        return None if self.cmaes_population is None else _pick(self.cmaes_population, k)

    def to_dict(self) -> dict[str, Any]:
        return {
            "gains": self.gains,
            "gain_range": list(self.gain_range),
            "durations": self.durations,
            "min_duration": self.min_duration,
            "duration_ratio": self.duration_ratio,
            "stages": list(self.stages),
            "cmaes_rollouts": list(self.cmaes_rollouts),
            "cmaes_sigma": list(self.cmaes_sigma),
            "cmaes_population": None if self.cmaes_population is None else list(self.cmaes_population),
            "refine_rounds": self.refine_rounds,
            "repeat_if_improved": self.repeat_if_improved,
            "ga_reals": self.ga_reals,
        } | ({} if self.robust is None else {"robust": self.robust.to_dict()})


SEARCH_KEYS = tuple(SearchSettings.__dataclass_fields__)


def search_key(key: str) -> str:
    """A ``[search]`` key under its current name (``polish_rounds`` -> ``refine_rounds``)."""
    return SEARCH_KEY_ALIASES.get(key, key)


def stage_name(name: str) -> str:
    """A stage name under its current name (``"polish"`` -> ``"refine"``)."""
    return STAGE_ALIASES.get(name, name)


@dataclass(frozen=True, eq=False)
class SearchSpace:
    """The genes of one task: K PSC indices, then ``n_real`` real genes in [0, 1] (module doc).

    Attributes:
        task: the task (its family's gains are the reference of the scales).
        settings: the ``[search]`` table.
        K: number of segments.
    """

    task: Task
    settings: SearchSettings
    K: int

    def __repr__(self) -> str:
        s = self.settings
        return record_repr("SearchSpace", K=self.K, n_real=self.n_real, gains=s.gains, durations=s.durations)

    def __post_init__(self) -> None:
        floor = self.floor_steps
        if self.settings.durations == "free" and self.K * floor > self.task.N:
            raise ScenarioError(
                f"search.min_duration = {self.settings.min_duration} s: K = {self.K} segments of at least "
                f"{floor} steps exceed the N = {self.task.N} steps of T; at most "
                f"{self.task.N // self.K * self.task.dt:g} s (whole steps of dt)"
            )

    # ------------------------------------------------------------------ layout
    @property
    def floor_steps(self) -> int:
        """Shortest segment in steps (>= 1)."""
        md = self.settings.min_duration
        return 1 if md is None else max(1, math.ceil(md / self.task.dt - 1e-9))

    @property
    def n_gain(self) -> int:
        C, n, m = len(self.task.controllers), self.task.n, len(self.task.arm.active)
        return {"fixed": 0, "global": 2 * n, "per-psc": 2 * C * m}[self.settings.gains]

    @property
    def n_duration(self) -> int:
        return self.K if self.settings.durations == "free" else 0

    @property
    def n_real(self) -> int:
        """Number of real genes."""
        return self.n_gain + self.n_duration

    @property
    def n_ga_real(self) -> int:
        """Number of real genes the GA searches (0 when ``settings.ga_reals`` is False)."""
        return self.n_real if self.settings.ga_reals else 0

    @property
    def neutral(self) -> np.ndarray:
        """The real genes of the scenario's own gains (scale 1, clipped to the range) and equal
        weights ``(n_real,)``."""
        lo, hi = self.settings.gain_range
        u_one = float(np.clip(math.log(1.0 / lo) / math.log(hi / lo), 0.0, 1.0))
        return np.concatenate([np.full(self.n_gain, u_one), np.full(self.n_duration, 0.5)])

    # ------------------------------------------------------------------ decoding
    def scales(self, reals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gain scales (kp, kv), each ``(B, C, n)``, of real genes ``(B, n_real)``."""
        U = np.atleast_2d(np.asarray(reals, dtype=float))
        B = U.shape[0]
        fam = self.task.controllers
        C, n = len(fam), self.task.n
        lo, hi = self.settings.gain_range
        s = lo * (hi / lo) ** np.clip(U[:, : self.n_gain], 0.0, 1.0)
        kp = np.ones((B, C, n))
        kv = np.ones((B, C, n))
        if self.settings.gains == "global":
            kp[:] = s[:, None, :n]
            kv[:] = s[:, None, n:]
        elif self.settings.gains == "per-psc":
            m = len(self.task.arm.active)
            half = C * m
            for c, psc in enumerate(fam):
                cols = list(psc.regulated)
                kp[:, c, cols] = s[:, c * m : (c + 1) * m]
                kv[:, c, cols] = s[:, half + c * m : half + (c + 1) * m]
        return kp, kv

    def starts(self, reals: np.ndarray) -> np.ndarray:
        """First step of each segment ``(B, K)`` int64 of real genes ``(B, n_real)``: segment k
        starts at k·floor + ⌈share_k · (N − K·floor)⌉ with share_k the weights' cumulative share."""
        U = np.atleast_2d(np.asarray(reals, dtype=float))
        B, K, N, f = U.shape[0], self.K, self.task.N, self.floor_steps
        w = 1.0 / (self.settings.duration_ratio - 1.0) + np.clip(U[:, self.n_gain : self.n_gain + K], 0.0, 1.0)
        share = np.cumsum(w, axis=1)[:, :-1] / w.sum(axis=1, keepdims=True)
        out = np.zeros((B, K), dtype=np.int64)
        # ceil, as the paper's equal segments: equal weights give kernel.params.segment_boundaries
        out[:, 1:] = np.arange(1, K) * f + np.ceil(share * (N - K * f) - 1e-9).astype(np.int64)
        return out

    def tables(self, reals: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gains kp, kv ``(B or 1, C, n)`` and segment starts ``(B or 1, K)`` of real genes
        ``(B, n_real)`` (None: the family's gains and the paper's equal segments)."""
        from ..kernel.params import gain_tables, segment_boundaries

        kp, kv = gain_tables(self.task.controllers)
        starts = segment_boundaries(self.task.N, self.K)[None, :]
        if reals is None or self.n_real == 0:
            return kp, kv, starts
        U = np.atleast_2d(np.asarray(reals, dtype=float))
        if U.shape[1] != self.n_real or not np.all(np.isfinite(U)):
            raise ScenarioError(f"real genes must be (B, {self.n_real}) finite numbers, got shape {U.shape}")
        if self.n_gain:
            kp_s, kv_s = self.scales(U)
            kp, kv = kp * kp_s, kv * kv_s
        if self.n_duration:
            starts = self.starts(U)
        return kp, kv, starts

    def decode(self, reals: np.ndarray | None) -> Schedule | None:
        """The ``Schedule`` of real genes ``(B, n_real)``; None without real genes (the paper's
        path: the family's gains and ``kernel``'s equal segments)."""
        return None if self.n_real == 0 else Schedule(*self.tables(reals))

    def describe(self, reals: np.ndarray | None) -> dict[str, Any]:
        """What one row of real genes ``(n_real,)`` means, for ``result.json``: gains kp, kv
        ``(C, n)`` per PSC, switching instants (s, the K − 1 inner ones) and segment durations."""
        kp, kv, starts = (a[0] for a in self.tables(None if reals is None else np.asarray(reals, float)[None, :]))
        task = self.task
        edges = np.append(starts, task.N) * task.dt
        return {
            "gains_mode": self.settings.gains,
            "durations_mode": self.settings.durations,
            "kp": kp.tolist(),
            "kv": kv.tolist(),
            "switching_times": (starts[1:] * task.dt).tolist(),
            "segment_durations": np.diff(edges).tolist(),
        }
