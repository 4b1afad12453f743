"""Data-only GA checkpoints: ``checkpoint.json`` in the run directory.

A checkpoint holds plain data only — the generation reached, the population (genes, objective,
constraints, violation and pymoo's per-individual counters), the GA's random state, the history
and the work counters — with the run's seed, its config (``ScenarioConfig.to_dict``) and a
fingerprint of the robot (SHA-256 of the URDF text the arm was built from, the passive joints, gravity).
Nothing is unpickled: a run directory is something people send each other, and a pickle runs
code when it is loaded. ``load`` validates every field and compares the run before anything is
used; each difference is named. What cannot change the result does not block a resume: the
checkpoint period, and the robot's path when its URDF content and split are the same (a moved
project folder). The backend does block it: the engines agree to ~1e-15, not bit for bit.

``restore`` puts the state into a freshly set-up pymoo GA, which then continues exactly as the
uninterrupted run would (the tests resume runs killed at any generation and compare bit for bit).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.core.population import Population
from pymoo.util.optimum import filter_optimum

from .._toml import MAX_DEPTH, nesting_error
from ..exceptions import UnderactuatedError
from ..results import Generation, generation_error
from ..rundir import atomic_write
from ..scenario import Scenario, ScenarioConfig
from ..scenario.space import stage_name

FILE = "checkpoint.json"
#: The pickled checkpoint of versions before data-only checkpoints (never loaded).
LEGACY_FILE = "checkpoint.pkl"
FORMAT = "underactuated-checkpoint/1"
#: Settings that may differ between a checkpoint and the resumed run (they cannot change it).
IGNORED = ("ga.checkpoint_every",)


def fingerprint(scenario: Scenario) -> dict[str, Any]:
    """What identifies the robot beyond its name or path: its URDF's SHA-256, its split and its
    gravity (m/s², which no URDF holds)."""
    arm = scenario.arm
    return {
        "urdf_sha256": hashlib.sha256(arm.urdf.encode()).hexdigest(),
        "passive": list(arm.passive),
        "joints": list(arm.joint_names),
        "gravity": arm.gravity.tolist(),
    }


def save(
    path: Path,
    algorithm: GA,
    scenario: Scenario,
    seed: int,
    history: list[Generation],
    elapsed: float,
    rollouts: int,
    diverged: int,
    stages: dict[str, Any] | None = None,
) -> Path:
    """Write the state after the last finished generation (and, once the GA is done, after the
    last finished stage: ``stages``, the next stage's index, the best row and the stage log) to
    ``path`` (atomically)."""
    pop = algorithm.pop
    X = np.asarray(pop.get("X"))
    mixed = scenario.space.n_ga_real > 0
    doc = {
        "format": FORMAT,
        "seed": seed,
        "config": scenario.to_dict(),
        "robot": fingerprint(scenario),
        "generation": sum(1 for h in history if h.stage == "ga"),
        "n_eval": int(algorithm.evaluator.n_eval),
        "rng": algorithm.random_state.bit_generator.state,
        "population": {
            "X": X.astype(float).tolist() if mixed else X.astype(np.int64).tolist(),
            "F": np.asarray(pop.get("F"), dtype=float).tolist(),
            "G": np.asarray(pop.get("G"), dtype=float).tolist(),
            "CV": np.asarray(pop.get("CV"), dtype=float).tolist(),
            "n_gen": [int(i.get("n_gen")) for i in pop],
            "n_iter": [int(i.get("n_iter")) for i in pop],
            "rank": [None if i.get("rank") is None else int(i.get("rank")) for i in pop],
            "evaluated": sorted(set().union(*(i.evaluated for i in pop))),
        },
        "history": [dataclasses.asdict(h) for h in history],
        "elapsed": float(elapsed),
        "rollouts": int(rollouts),
        "diverged": int(diverged),
    }
    if stages is not None:
        doc["stages"] = {
            "next": int(stages["next"]),
            "genes": np.asarray(stages["genes"]).astype(int).tolist(),
            "reals": None if stages["reals"] is None else np.asarray(stages["reals"], float).tolist(),
            "log": stages["log"],
            **{k: stages[k] for k in ("ga_stopped", "stopped") if isinstance(stages.get(k), str)},
        }
    return atomic_write(path, (json.dumps(doc, allow_nan=True) + "\n").encode())


def _flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict) and k in ("ga", "search"):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _differences(saved: dict[str, Any], scenario: Scenario, seed: int) -> list[str]:
    diffs = []
    if saved.get("seed") != seed:
        diffs.append(f"seed {saved.get('seed')!r} -> {seed!r}")
    try:
        old = _flat(ScenarioConfig.from_dict(saved.get("config") or {}).to_dict())
    except UnderactuatedError as exc:
        return diffs + [f"its config is not valid ({exc})"]
    new = _flat(scenario.to_dict())
    robot, now = saved.get("robot") or {}, fingerprint(scenario)
    if "gravity" not in robot:  # a checkpoint written before gravity was kept: ran at the arm's gravity
        now.pop("gravity")
    ignored = IGNORED + (("robot",) if robot == now else ())  # the same URDF at another path: a moved folder
    reached = saved.get("generation")
    if isinstance(reached, int) and isinstance(new.get("ga.generations"), int) and new["ga.generations"] >= reached:
        ignored += ("ga.generations",)  # more generations: the run is extended (``load``)
    for key in sorted(set(old) | set(new)):
        if key not in ignored and old.get(key) != new.get(key):
            diffs.append(f"{key} {old.get(key)!r} -> {new.get(key)!r}")
    if robot.get("urdf_sha256") != now["urdf_sha256"]:
        diffs.append("the robot's URDF content changed")
    for key in ("passive", "joints", "gravity"):
        if key in now and robot.get(key) != now[key]:
            diffs.append(f"robot {key} {robot.get(key)!r} -> {now[key]!r}")
    return diffs


#: Longest run a checkpoint may have taken so far, s (ten years: beyond it, not a real run's).
MAX_ELAPSED = 3.2e8


def _is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _is_real(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _array(pop: dict[str, Any], key: str, shape: tuple[int, int], dtype: type) -> np.ndarray:
    try:
        rows = pop[key]
        if not (isinstance(rows, list) and all(isinstance(r, list) and all(map(_is_real, r)) for r in rows)):
            raise TypeError("not a list of rows of numbers")
        a = np.array(rows, dtype=float)
        if dtype is not float:
            if not np.all(np.isfinite(a)) or np.any(a != np.round(a)):
                raise ValueError("not whole numbers")
            a = a.astype(dtype)
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"population.{key} is missing or not numeric ({exc})") from exc
    if a.shape != shape:
        raise ValueError(f"population.{key} has shape {a.shape}, expected {shape}")
    return a


def load(path: Path, scenario: Scenario, seed: int) -> dict[str, Any]:
    """Read and validate the checkpoint at ``path`` for this scenario and seed.

    A checkpoint of the same run with fewer generations than ``scenario`` (a finished or stopped
    run) is extended: the GA goes on from it, exactly as a run made with that many generations from
    the start (pymoo's GA does not look at its generation budget), and the later stages rerun.

    Raises:
        UnderactuatedError: no checkpoint (or only an old pickled one), a corrupt one, or one of
            another run (every differing setting named).
    """
    legacy = path.parent / LEGACY_FILE
    if not path.is_file():
        if legacy.exists():
            raise UnderactuatedError(
                f"{legacy} was written by an older version and is never loaded (a pickle can run code); "
                "start afresh without --resume"
            )
        raise UnderactuatedError(f"nothing to resume: no checkpoint at {path}")
    try:
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except RecursionError:
            raise ValueError(f"its lists or objects nest more than {MAX_DEPTH} levels deep") from None
        where = nesting_error(doc)
        if where is not None:
            raise ValueError(f"{where} nests lists or objects more than {MAX_DEPTH} levels deep")
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            raise ValueError(f"not a {FORMAT} file")
        if not _is_int(doc.get("seed")):
            raise ValueError(f"seed must be an integer, got {doc.get('seed')!r:.80}")
        if not isinstance(doc.get("config"), dict) or not isinstance(doc.get("robot", {}), dict):
            raise ValueError("config and robot must be objects")
        diffs = _differences(doc, scenario, seed)
        if diffs:
            raise UnderactuatedError(
                f"checkpoint {path} belongs to another run: {'; '.join(diffs)}. Resume with the same "
                "scenario, settings and seed, or start afresh without --resume"
            )
        P, K, D = scenario.population, scenario.segments, scenario.space.n_ga_real
        c = scenario.objective.n_constraints
        pop = doc["population"]
        state: dict[str, Any] = {
            "X": _array(pop, "X", (P, K + D), float if D else np.int64),
            "F": _array(pop, "F", (P, 1), float),
            "G": _array(pop, "G", (P, c), float),
            "CV": _array(pop, "CV", (P, 1), float),
        }
        if not np.all(np.isfinite(state["F"])):
            raise ValueError("population.F holds objectives that are not finite numbers")
        if np.any(state["CV"] < 0) or np.any(np.isnan(state["CV"])) != np.any(np.isnan(state["G"])):
            raise ValueError("population.CV must be violations >= 0 (NaN only where G has NaN)")
        ints, reals = state["X"][:, :K], state["X"][:, K:]
        if not np.all(np.isfinite(state["X"])) or np.any(ints != np.round(ints)):
            raise ValueError("population.X holds genes that are not whole numbers")
        if ints.min() < 0 or ints.max() > scenario.n_psc - 1:
            raise ValueError(f"population.X holds genes outside 0..{scenario.n_psc - 1}")
        if reals.size and (reals.min() < 0 or reals.max() > 1):
            raise ValueError("population.X holds real genes outside [0, 1]")
        for key in ("n_gen", "n_iter", "rank"):
            values = pop[key]
            if (
                not isinstance(values, list)
                or len(values) != P
                or not all((v is None and key == "rank") or (_is_int(v) and v >= 0) for v in values)
            ):
                raise ValueError(f"population.{key} must be {P} integers >= 0" + (" or null" if key == "rank" else ""))
            state[key] = values
        evaluated = pop["evaluated"]
        if not isinstance(evaluated, list) or not all(isinstance(e, str) for e in evaluated):
            raise ValueError("population.evaluated must be a list of names")
        state["evaluated"] = set(evaluated)
        generation = doc["generation"]
        if not _is_int(generation) or not 1 <= generation <= scenario.generations:
            raise ValueError(f"generation {generation!r} is not in 1..{scenario.generations}")
        if not isinstance(doc["history"], list):
            raise ValueError("history must be a list of generations")
        for i, h in enumerate(doc["history"]):
            why = generation_error(h)
            if why is not None:
                raise ValueError(f"history[{i}] {why}")
        state["history"] = [Generation(**h) for h in doc["history"]]
        ga_lines = sum(1 for h in state["history"] if h.stage == "ga")
        if ga_lines != generation:
            raise ValueError(f"the history has {ga_lines} GA lines for generation {generation}")
        state["stages"] = _stages(doc.get("stages"), scenario)
        saved_generations = ((doc.get("config") or {}).get("ga") or {}).get("generations")
        extended = isinstance(saved_generations, int) and scenario.generations > saved_generations
        if state["stages"] is not None and extended and generation < scenario.generations:
            # extended with more generations: the GA goes on from its last population, and the later
            # stages run again after it (they start from the GA's answer); their history lines go
            later = sum(int(e.get("rollouts", 0)) for e in state["stages"]["log"] if e["stage"] != "ga")
            state["stages"] = None
            state["history"] = [h for h in state["history"] if h.stage == "ga"]
            if not _is_int(doc["rollouts"]) or doc["rollouts"] < later:
                raise ValueError("rollouts must be an integer, at least the later stages' rollouts")
            doc["rollouts"] = doc["rollouts"] - later  # the GA's own count goes on
        if state["stages"] is not None and generation != scenario.generations and not state["stages"].get("ga_stopped"):
            raise ValueError(
                f"a stage block at GA generation {generation} of {scenario.generations}: the later "
                "stages start only after the whole GA"
            )
        rng = doc["rng"]
        if not isinstance(rng, dict) or rng.get("bit_generator") != "PCG64":
            raise ValueError("rng is not a PCG64 state")
        for key in ("n_eval", "rollouts", "diverged"):
            if not _is_int(doc[key]) or doc[key] < 0:
                raise ValueError(f"{key} must be an integer >= 0")
        elapsed = doc["elapsed"]
        if not (_is_real(elapsed) and math.isfinite(elapsed) and 0 <= elapsed <= MAX_ELAPSED):
            raise ValueError(f"elapsed must be a number of seconds in [0, {MAX_ELAPSED:g}]")
        state.update(
            generation=generation,
            rng=rng,
            n_eval=doc["n_eval"],
            rollouts=doc["rollouts"],
            diverged=doc["diverged"],
            elapsed=float(doc["elapsed"]),
        )
        return state
    except UnderactuatedError:
        raise
    except (OSError, ValueError, KeyError, TypeError, OverflowError, AttributeError, RecursionError) as exc:
        raise UnderactuatedError(f"checkpoint {path} is corrupt ({exc}); delete it to start afresh") from exc


def _stages(raw: Any, scenario: Scenario) -> dict[str, Any] | None:
    """The validated stage block of a checkpoint (None before the GA is done)."""
    if raw is None:
        return None
    K, D, names = scenario.segments, scenario.space.n_real, scenario.search.stages
    if not isinstance(raw, dict):
        raise ValueError("stages must be an object")
    nxt = raw.get("next")
    if not isinstance(nxt, int) or isinstance(nxt, bool) or not 1 <= nxt <= len(names):
        raise ValueError(f"stages.next {nxt!r} is not in 1..{len(names)}")
    if not (isinstance(raw.get("genes"), list) and all(_is_int(g) for g in raw["genes"])):
        raise ValueError(f"stages.genes must be {K} PSC indices")
    if raw.get("reals") is not None and not (isinstance(raw["reals"], list) and all(map(_is_real, raw["reals"]))):
        raise ValueError(f"stages.reals must be {D} numbers in [0, 1]")
    genes = np.array(raw.get("genes"), dtype=float)
    if (
        genes.shape != (K,)
        or not np.all(np.isfinite(genes))
        or np.any(genes != np.round(genes))
        or genes.min() < 0
        or genes.max() >= scenario.n_psc
    ):
        raise ValueError(f"stages.genes must be {K} PSC indices")
    genes = genes.astype(np.int64)
    reals = raw.get("reals")
    if (reals is None) != (D == 0):
        raise ValueError(f"stages.reals must be {D} numbers" if D else "stages.reals must be null")
    if reals is not None:
        reals = np.array(reals, dtype=float)
        if reals.shape != (D,) or not np.all((reals >= 0) & (reals <= 1)):  # (NaN fails both)
            raise ValueError(f"stages.reals must be {D} numbers in [0, 1]")
    log = raw.get("log")
    if isinstance(log, list):  # a stage named by its old name ("polish") is the same stage
        log = [
            {**e, "stage": stage_name(e["stage"])} if isinstance(e, dict) and isinstance(e.get("stage"), str) else e
            for e in log
        ]
    if (
        not isinstance(log, list)
        or len(log) != nxt
        or not all(isinstance(e, dict) and e.get("stage") == names[i] for i, e in enumerate(log))
    ):
        raise ValueError(f"stages.log must hold the {nxt} stages done, {list(names[:nxt])}")
    for i, e in enumerate(log):
        ok = _is_int(e.get("rollouts")) and e["rollouts"] >= 0
        ok = ok and _is_real(e.get("fitness"))
        ok = (
            ok
            and math.isfinite(e["fitness"])
            and all(isinstance(e.get(k, False), bool) for k in ("skipped", "changed", "moved"))
        )
        ok = ok and set(e) <= {"stage", "rollouts", "fitness", "skipped", "changed", "moved", "why"}
        ok = ok and isinstance(e.get("why", ""), str)
        if not ok:
            raise ValueError(
                f"stages.log[{i}] must have stage, rollouts (integer >= 0), fitness (a number) and "
                "skipped / changed / moved (booleans)"
            )
    out = {"next": nxt, "genes": genes, "reals": reals, "log": log}
    for key in ("ga_stopped", "stopped"):  # the GA (or the search) ended early on purpose: by which rule
        if isinstance(raw.get(key), str):
            out[key] = raw[key]
    return out


def restore(algorithm: GA, state: dict[str, Any]) -> None:
    """Put a loaded ``state`` into ``algorithm``, set up (``GA.setup``) but not yet run."""
    pop = Population.new("X", state["X"])
    for i, ind in enumerate(pop):
        ind.F, ind.G, ind.H, ind.CV = state["F"][i], state["G"][i], np.empty(0), state["CV"][i]
        ind.evaluated = set(state["evaluated"])
        ind.set("n_gen", state["n_gen"][i])
        ind.set("n_iter", state["n_iter"][i])
        if state["rank"][i] is not None:
            ind.set("rank", np.int64(state["rank"][i]))
    try:
        algorithm.random_state.bit_generator.state = state["rng"]
    except (TypeError, ValueError, KeyError) as exc:
        raise UnderactuatedError(f"the checkpoint's random state is not valid ({exc})") from exc
    algorithm.pop = pop
    algorithm.is_initialized = True
    algorithm.start_time = time.time()  # pymoo's wall clock of the run (its _initialize sets it)
    algorithm.evaluator.n_eval = state["n_eval"]
    algorithm.n_iter = state["generation"]  # the generation done, as pymoo's _post_advance sees it
    algorithm.opt = filter_optimum(algorithm.pop, least_infeasible=True)  # pymoo's _set_optimum
    algorithm.termination.update(algorithm)
    algorithm.n_iter = state["generation"] + 1
