"""Scenarios: a task and GA settings from a TOML file, as a frozen config and the runtime built from it.

A scenario TOML holds (defaults in brackets): ``robot`` (shipped name or URDF path, relative
to the file), ``passive`` [from the URDF], ``kp``, ``kv`` [``default_gains``], ``x0``, ``goal``
((2n,) [q; v], rad, rad/s), ``T`` [10 s], ``dt`` [0.01 s], ``segments`` K [50], ``weights``
W (2n,), ``terminal_weight`` [0], ``constraint`` ["feasibility" | "penalty"], ``penalty`` λ
[4000], ``path_penalty`` λ₁ [800], ``path_tolerance`` ε [0.019 m], ``clearance_margin`` [0 m],
``final_tolerance`` [none; rad, a constraint on max |q(T) − q_goal|],
``[[obstacles]]`` (see ``collision.Obstacle``), ``path`` (``"tip-line"`` or a list of points),
``singular_policy`` ["infeasible"], ``singular_tol`` [1e-2], ``torque_limit`` [none],
``limits`` [none; ``"urdf"`` or a table ``{lower, upper, velocity}`` of joint limits, rad and rad/s,
constraints of the search and a barrier of the polish], ``gravity`` [what the robot declares: its
spec, else Pinocchio's 9.81 m/s² along −z; a magnitude along −z or a world vector (3,), m/s²],
``replay_tolerance`` [0.01 rad; the largest difference of
the final joint angles allowed between the plan at dt and its replay at dt/10],
``backend`` ["auto" | "pinocchio" | "compiled"], ``seed`` [0], ``description``,
``package_dirs`` [the URDF's folder and parents; folders for ``package://`` meshes],
``cost_terms`` [none; ``"module:function"`` terms added to the objective],
``rest_tolerance`` [none; rad/s, a constraint on max |q̇(T)|], a ``[ga]`` table:
``population`` [100], ``generations`` [300], ``mutation`` (per-gene probability) [1/K],
``crossover`` (probability) [0.9], ``checkpoint_every`` [10], and a ``[search]`` table
(``space.SearchSettings``: real genes for the gains and switching instants, and the stages GA,
CMA-ES, polish) [the paper's: fixed gains, equal segments, the GA alone].

- ``ScenarioConfig`` is that file as a frozen record with the same nesting (``config.ga`` is a
  ``GASettings``); it is validated when it is made (from TOML, overrides or the constructor)
  and needs no robot to exist.
- ``Runtime`` is what the config builds once: the arm, its PSCs, the obstacle scene, the tip
  path, the engines' ``Task`` and (lazily) the engine.
- ``Scenario`` pairs them; ``replace`` of settings that do not change the robot (GA settings,
  constraint handling, the horizon, ...) reuses the parts of the runtime they do not touch.

Modules, each using only the ones before it: ``space`` (``SearchSettings``, ``SearchSpace``: the
``[search]`` table and the real genes beside the sequence) -> ``limits`` (``check_limits``,
``resolve_limits``: the ``limits`` key) -> ``config`` (``GASettings``,
``ScenarioConfig``: the settings and their checks) -> ``runtime`` (``Runtime``: the arm loaded
and the parts built from it) -> ``scenario`` (``Scenario``) -> ``files`` (``builtin_names``,
``load_scenario``, ``parse_overrides``: TOML files and ``--set`` overrides).
"""

from __future__ import annotations

from .config import GA_KEYS, MAX_STEPS, SCENARIO_KEYS, GASettings, ScenarioConfig
from .files import builtin_names, load_scenario, parse_overrides
from .runtime import ARM_PREFIX, ERD_PREFIX, Runtime
from .scenario import Scenario
from .space import SEARCH_KEYS, STAGES, SearchSettings, SearchSpace, stage_name

__all__ = [
    "ARM_PREFIX",
    "ERD_PREFIX",
    "GA_KEYS",
    "MAX_STEPS",
    "SCENARIO_KEYS",
    "SEARCH_KEYS",
    "STAGES",
    "GASettings",
    "Runtime",
    "Scenario",
    "ScenarioConfig",
    "SearchSettings",
    "SearchSpace",
    "builtin_names",
    "load_scenario",
    "parse_overrides",
    "stage_name",
]
