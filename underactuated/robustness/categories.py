"""The six categories of double_pendulum's robustness benchmark ("robustness v2") as data, for n
links: which plant change and which disturbance every run gets.

``runs(protocol)`` lists the runs of the categories asked for, in this order:

* ``model``: one parameter at a time over its grid, the controller keeping its nominal model:
  ``Ir`` (motor inertia, kg m²), then per link i = 1..n ``m{i}r{i}`` (first mass moment factor),
  ``m{i}`` (mass factor, i >= 2 only: link 1's mass alone cannot change the motion of a chain on
  a fixed revolute joint when m1 r1 and I1 are held, which is why the benchmark has no m1),
  ``I{i}`` (inertia factor), ``b{i}`` (damping added, N m s/rad), ``cf{i}`` (Coulomb cf, N m):
  5n parameters, one run per (parameter, level);
* ``measurement_noise``: Gaussian noise of sigma rad/s on every measured velocity, ``reps`` per level;
* ``u_noise``: Gaussian noise of sigma N m on every active joint's torque (0 on passive joints);
* ``u_responsiveness``: the actuator's response factor k, one run per level;
* ``delay``: the measurement delayed by ``int(delay / dt)`` steps (the benchmark's rounding, so
  ``int(0.006 / 0.002) == 2``), one run per level;
* ``perturbation``: ``perturbation_runs`` runs of Gaussian torque pulses on every joint
  (``pulses``); its "level" is the run's index.

Common random numbers: every draw comes from ``rng(seed, category, level, rep)``, a
``np.random.default_rng(SeedSequence([seed, category number, level, rep]))``, never from the
controller, so two controllers scored with one seed face the same noise and pulses.

Memory: a ``RunSpec`` holds no stream; ``RunSpec.disturbance()`` draws its (N, n) arrays when
called (the same arrays every call), so a caller materialises a batch at a time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._repr import record_repr
from ..exceptions import SimulationError
from .plants import PlantChange
from .reference import Disturbance

__all__ = [
    "CATEGORIES",
    "GRIDS",
    "PULSE_AMPLITUDE",
    "PULSE_SPACING",
    "PULSE_WIDTH",
    "PULSES_PER_JOINT",
    "Protocol",
    "RunSpec",
    "model_change",
    "parameter_kind",
    "model_parameters",
    "pulses",
    "rng",
    "runs",
]

#: The categories, in the benchmark's order; a category's number (for ``rng``) is its index.
CATEGORIES = (
    "model",
    "measurement_noise",
    "u_noise",
    "u_responsiveness",
    "delay",
    "perturbation",
)

#: The (start, stop) of every ``np.linspace`` grid: model parameters by kind ("Ir" kg m²; "mr",
#: "m", "I" factors; "b" N m s/rad; "cf" N m), noise sigma (rad/s, N m), response k, delay s.
GRIDS: dict[str, tuple[float, float]] = {
    "Ir": (0.0, 1e-4),
    "mr": (0.75, 1.25),
    "m": (0.75, 1.25),
    "I": (0.75, 1.25),
    "b": (-0.1, 0.1),
    "cf": (-0.2, 0.2),
    "measurement_noise": (0.0, 0.5),
    "u_noise": (0.0, 1.1),
    "u_responsiveness": (0.1, 2.0),
    "delay": (0.0, 0.04),
}

#: Pulses per joint in a perturbation run.
PULSES_PER_JOINT = 3
#: The smallest spacing d of pulse centres, s (unless the horizon is too short: ``pulses``).
PULSE_SPACING = 1.0
#: The range of pulse widths sigma, s.
PULSE_WIDTH = (0.05, 0.1)
#: The range of pulse amplitudes |a|, N m.
PULSE_AMPLITUDE = (0.5, 5.0)


@dataclass(frozen=True)
class Protocol:
    """What the runs are built for.

    Attributes:
        n: number of joints.
        active: 0-based indices of the actuated joints.
        N: steps per run.
        dt: time step, s.
        levels: grid points L per category (>= 2).
        reps: runs per level of the noise categories (>= 1).
        perturbation_runs: runs of the perturbation category (>= 1).
        seed: the common-random-numbers seed (>= 0).
    """

    n: int
    active: tuple[int, ...]
    N: int
    dt: float
    levels: int = 21
    reps: int = 10
    perturbation_runs: int = 50
    seed: int = 0

    def __post_init__(self) -> None:
        for name, low in (("n", 1), ("N", 1), ("levels", 2), ("reps", 1), ("perturbation_runs", 1), ("seed", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise SimulationError(f"{name} = {value!r}: must be a whole number >= {low}")
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise SimulationError(f"dt = {self.dt!r}: must be a finite number of seconds > 0")
        if any(not 0 <= j < self.n for j in self.active) or len(set(self.active)) != len(self.active):
            raise SimulationError(f"active = {self.active!r}: must be distinct joint indices in 0..{self.n - 1}")

    @property
    def T(self) -> float:
        """The horizon N dt, s."""
        return self.N * self.dt


@dataclass(frozen=True, eq=False)
class RunSpec:
    """One run of the protocol.

    Attributes:
        category: one of ``CATEGORIES``.
        parameter: the model parameter (``model_parameters``) or None.
        level: the level index (perturbation: the run's index).
        value: the level's value (model: factor, kg m², N m s/rad or N m; noise sigma; response k;
            delay s; perturbation: the run's index).
        rep: the repetition at this level (0 unless a noise category).
        change: the plant change (a shared ``PlantChange()`` outside ``model``).
        delay: the measurement delay in steps, ``int(value / dt)`` for ``delay``, else 0.
        protocol: the ``Protocol`` it belongs to (for the draws).
    """

    category: str
    parameter: str | None
    level: int
    value: float
    rep: int
    change: PlantChange
    delay: int
    protocol: Protocol

    def __repr__(self) -> str:
        return record_repr(
            "RunSpec",
            category=self.category,
            parameter=self.parameter,
            level=self.level,
            value=self.value,
            rep=self.rep,
        )

    def disturbance(self) -> Disturbance:
        """The run's ``Disturbance``; its streams ``(N, n)`` are drawn now from ``rng`` (the same
        arrays at every call)."""
        p, c = self.protocol, self.category
        if c == "measurement_noise":
            return Disturbance(velocity_noise=self.value * _normal(p, c, self.level, self.rep))
        if c == "u_noise":
            noise = self.value * _normal(p, c, self.level, self.rep)
            passive = [j for j in range(p.n) if j not in p.active]
            noise[:, passive] = 0.0
            return Disturbance(torque_noise=noise)
        if c == "u_responsiveness":
            return Disturbance(response=float(self.value))
        if c == "delay":
            return Disturbance(delay=self.delay)
        if c == "perturbation":
            return Disturbance(pulses=pulses(rng(p.seed, c, self.level, self.rep), p.n, p.N, p.dt))
        return Disturbance()


def rng(seed: int, category: str, level: int, rep: int) -> np.random.Generator:
    """The generator of one run's draws: ``default_rng(SeedSequence([seed, number, level, rep]))``
    with ``number`` the category's index in ``CATEGORIES``."""
    if category not in CATEGORIES:
        raise SimulationError(f"category {category!r}: choose one of {', '.join(CATEGORIES)}")
    number = CATEGORIES.index(category)
    return np.random.default_rng(np.random.SeedSequence([int(seed), number, int(level), int(rep)]))


def _normal(p: Protocol, category: str, level: int, rep: int) -> np.ndarray:
    return rng(p.seed, category, level, rep).standard_normal((p.N, p.n))


def pulse_centres(gen: np.random.Generator, T: float, P: int) -> tuple[np.ndarray, float]:
    """P pulse centres (s, in drawing order, before the shuffle) and the spacing d used: the
    benchmark's mu_1 = d + U w, mu_i = mu_(i-1) + d + U w with w = (T - (P + 1) d) / P, d = 1 s,
    U uniform in [0, 1). When w < 0 (many joints or a short T) d = T / (P + 1) and w = 0 (evenly
    spaced centres)."""
    d = PULSE_SPACING
    wiggle = (T - (P + 1) * d) / P
    if wiggle < 0:
        d, wiggle = T / (P + 1), 0.0
    mu = np.empty(P)
    mu[0] = d + gen.random() * wiggle
    for i in range(1, P):
        mu[i] = mu[i - 1] + d + gen.random() * wiggle
    return mu, d


def pulse_parameters(gen: np.random.Generator, n: int, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The centres mu (s), widths sigma (s) and amplitudes a (N m) of a perturbation run, each
    ``(n, PULSES_PER_JOINT)`` (row j: joint j's pulses), drawn in the benchmark's order: centres
    (``pulse_centres``), shuffled, widths uniform in ``PULSE_WIDTH``, amplitudes uniform in
    ±(5 − 0.5) then moved out by 0.5 sign(a) (|a| in ``PULSE_AMPLITUDE``)."""
    P = PULSES_PER_JOINT * n
    mu, _ = pulse_centres(gen, T, P)
    gen.shuffle(mu)
    sigma = gen.uniform(PULSE_WIDTH[0], PULSE_WIDTH[1], P)
    low, high = PULSE_AMPLITUDE
    a = gen.uniform(-(high - low), high - low, P)
    a += low * np.sign(a)
    shape = (n, PULSES_PER_JOINT)
    return mu.reshape(shape), sigma.reshape(shape), a.reshape(shape)


def pulses(gen: np.random.Generator, n: int, N: int, dt: float) -> np.ndarray:
    """The pulse torques ``(N, n)`` N m of one perturbation run on a horizon of N steps of dt s:
    at step k (t = k dt) joint j gets Σ a exp(−(t − mu)² / (2 sigma²)) over its pulses
    (``pulse_parameters``; every joint, passive ones too)."""
    mu, sigma, a = pulse_parameters(gen, n, N * dt)
    t = np.arange(N) * dt
    out = np.zeros((N, n))
    for j in range(n):
        for mu_i, s_i, a_i in zip(mu[j], sigma[j], a[j], strict=True):
            out[:, j] += a_i * np.exp(-((t - mu_i) ** 2) / (2.0 * s_i**2))
    return out


def model_parameters(n: int) -> tuple[str, ...]:
    """The 5n model parameters: ``Ir``, then per link i ``m{i}r{i}``, ``m{i}`` (i >= 2), ``I{i}``,
    ``b{i}``, ``cf{i}``."""
    names = ["Ir"]
    for i in range(1, n + 1):
        names += [f"m{i}r{i}"] + ([f"m{i}"] if i >= 2 else []) + [f"I{i}", f"b{i}", f"cf{i}"]
    return tuple(names)


def parameter_kind(name: str) -> tuple[str, int]:
    """A model parameter's grid kind ("Ir", "mr", "m", "I", "b", "cf") and 0-based link."""
    if name == "Ir":
        return "Ir", -1
    for kind in ("cf", "b", "I", "m"):
        if name.startswith(kind):
            rest = name[len(kind) :]
            if kind == "m" and "r" in rest:
                return "mr", int(rest.split("r")[0]) - 1
            return kind, int(rest) - 1
    raise SimulationError(f"model parameter {name!r}: not one of Ir, m<i>r<i>, m<i>, I<i>, b<i>, cf<i>")


def model_change(name: str, value: float, n: int) -> PlantChange:
    """The ``PlantChange`` of model parameter ``name`` (``model_parameters``) at ``value``."""
    kind, i = parameter_kind(name)
    if kind == "Ir":
        return PlantChange(rotor=float(value))
    arr = np.ones(n) if kind in ("mr", "m", "I") else np.zeros(n)
    arr[i] = value
    if kind == "mr":
        return PlantChange(lever=arr)
    if kind == "m":
        return PlantChange(mass=arr)
    if kind == "I":
        return PlantChange(inertia=arr)
    if kind == "b":
        return PlantChange(damping=arr)
    return PlantChange(coulomb=arr)


def check_categories(categories: object) -> tuple[str, ...]:
    """The categories asked for (None: all), in ``CATEGORIES`` order; ``SimulationError`` names
    an unknown or repeated one, or none at all."""
    if categories is None:
        return CATEGORIES
    wanted = [categories] if isinstance(categories, str) else list(categories)  # type: ignore[call-overload]
    bad = [c for c in wanted if c not in CATEGORIES]
    if bad:
        raise SimulationError(f"unknown categories {', '.join(map(repr, bad))}; choose from {', '.join(CATEGORIES)}")
    if not wanted or len(set(wanted)) != len(wanted):
        raise SimulationError(f"categories {wanted!r}: give each of {', '.join(CATEGORIES)} at most once, at least one")
    return tuple(c for c in CATEGORIES if c in wanted)


def runs(protocol: Protocol, categories: object = None) -> list[RunSpec]:
    """Every run of ``categories`` (None: all; module doc), grouped by category in
    ``CATEGORIES`` order. At the defaults for n joints: 21·5n + 210 + 210 + 21 + 21 + 50."""
    p, L = protocol, protocol.levels
    nominal = PlantChange()
    out: list[RunSpec] = []

    def add(category: str, parameter: str | None, level: int, value: float, rep: int = 0, **kw) -> None:
        change = kw.pop("change", nominal)
        out.append(RunSpec(category, parameter, level, float(value), rep, change, kw.pop("delay", 0), p))

    for category in check_categories(categories):
        if category == "model":
            for name in model_parameters(p.n):
                kind, _ = parameter_kind(name)
                for level, value in enumerate(np.linspace(*GRIDS[kind], L)):
                    add(category, name, level, value, change=model_change(name, value, p.n))
        elif category in ("measurement_noise", "u_noise"):
            for level, value in enumerate(np.linspace(*GRIDS[category], L)):
                for rep in range(p.reps):
                    add(category, None, level, value, rep)
        elif category == "u_responsiveness":
            for level, value in enumerate(np.linspace(*GRIDS[category], L)):
                add(category, None, level, value)
        elif category == "delay":
            for level, value in enumerate(np.linspace(*GRIDS[category], L)):
                add(category, None, level, value, delay=int(float(value) / p.dt))
        else:
            for k in range(p.perturbation_runs):
                add(category, None, k, k)
    return out
