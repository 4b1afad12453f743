"""Files and values people send each other, tampered with (issue 29): trajectory.npz arrays that
would inflate to gigabytes, lists nested 10,000 deep in any TOML, ``--set`` value, sweep file or
checkpoint, numbers that overflow the objective's arithmetic, checkpoint fields of the wrong type
or range, and sweep cell files planted to fake a row or a complete cell. Each is refused with an
error naming the file and the key; through the CLI, one line and exit 2."""

from __future__ import annotations

import io
import json
import math
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from underactuated import search
from underactuated.cli import main
from underactuated.exceptions import ScenarioError, UnderactuatedError
from underactuated.results import Result, check_run, load_result
from underactuated.scenario import builtin_names, load_scenario, parse_overrides
from underactuated.search import checkpoint
from underactuated.sweep import cells, load_sweep
from underactuated.sweep.table import doc_columns
from underactuated.sweep.worker import cell_row, complete

DEEP = 10_000


def deep(n: int = DEEP) -> str:
    return "[" * n + "1" + "]" * n


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("paper-4.1-obstacle", T=2.0, segments=4)


@pytest.fixture(scope="module")
def saved(scenario, tmp_path_factory) -> Path:
    return Result.from_genes(scenario, [0, 1, 2, 0]).save(tmp_path_factory.mktemp("saved") / "run", figures=False)


@pytest.fixture
def run(saved, tmp_path) -> Path:
    return Path(shutil.copytree(saved, tmp_path / "run"))


def one_error_line(capsys, code: int) -> str:
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert ": error: " in err
    return err


# ---------------------------------------------------------------------------- 1. npz bombs
def _npy_header(shape: tuple[int, ...], descr: str = "<f8") -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False, "shape": shape})
    return buf.getvalue()


def _replace_members(npz: Path, members: dict[str, bytes]) -> None:
    with zipfile.ZipFile(npz) as zf:
        kept = {i.filename: zf.read(i) for i in zf.infolist() if i.filename not in members}
    with zipfile.ZipFile(npz, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in {**kept, **members}.items():
            zf.writestr(name, data)


@pytest.mark.parametrize("key", ["t", "q", "v", "tau", "active", "tip", "genes"])
def test_an_npz_header_claiming_a_huge_shape_is_refused_before_any_data_is_read(run, key):
    shape = (10**9,) if key in ("t", "active", "genes") else (10**9, 3)
    descr = "<i8" if key in ("active", "genes") else "<f8"
    _replace_members(run / "trajectory.npz", {f"{key}.npy": _npy_header(shape, descr) + b"\0" * 64})
    assert (run / "trajectory.npz").stat().st_size < 200_000
    with pytest.raises(UnderactuatedError, match=rf"trajectory.npz: array '{key}' claims shape \(1000000000"):
        load_result(run)
    with pytest.raises(UnderactuatedError, match="claims shape"):
        check_run(run)


def test_a_compressed_zeros_array_of_a_wrong_huge_shape_is_not_inflated(run):
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.zeros((2_000_000, 3)))  # 48 MB that deflates to ~50 kB
    _replace_members(run / "trajectory.npz", {"q.npy": buf.getvalue()})
    assert (run / "trajectory.npz").stat().st_size < 1_000_000
    with pytest.raises(UnderactuatedError, match=r"'q' claims shape \(2000000, 3\).*at most \(201, 3\)"):
        load_result(run)


@pytest.mark.parametrize(
    "key, header",
    [
        ("t", _npy_header((201, 2))),  # another number of dimensions
        ("q", _npy_header((201, 3), "|O")),  # objects (a pickle) are never read
        ("stop", _npy_header((5,), "<i8")),  # a flag is a scalar
    ],
)
def test_an_npz_header_of_the_wrong_kind_is_refused_naming_the_array(run, key, header):
    _replace_members(run / "trajectory.npz", {f"{key}.npy": header + b"\0" * 64})
    with pytest.raises(UnderactuatedError, match=rf"array '{key}'"):
        load_result(run)


def test_show_of_an_npz_bomb_is_one_error_line(run, tmp_path, capsys):
    _replace_members(run / "trajectory.npz", {"tau.npy": _npy_header((10**9, 3)) + b"\0" * 64})
    code = main(["show", str(run), "--html", str(tmp_path / "page.html")])
    assert "'tau' claims shape (1000000000, 3)" in one_error_line(capsys, code)
    assert not (tmp_path / "page.html").exists()


def test_an_untampered_run_still_loads(saved):
    assert load_result(saved).genes.tolist() == [0, 1, 2, 0]
    assert check_run(saved)["genes"] == [0, 1, 2, 0]


# ---------------------------------------------------------------------------- 2. nesting
def test_a_toml_nested_10000_deep_is_one_error_line(tmp_path, capsys):
    toml = tmp_path / "deep.toml"
    toml.write_text(f'robot = "paper-3r"\nx0 = {deep()}\ngoal = [0, 0, 0, 0, 0, 0]\nweights = [1, 1, 1, 1, 1, 1]\n')
    with pytest.raises(ScenarioError, match="deep.toml.*nest"):
        load_scenario(toml)
    err = one_error_line(capsys, main(["run", str(toml), "--out", str(tmp_path / "o")]))
    assert "deep.toml" in err


@pytest.mark.parametrize("depth", [40, 500, DEEP])
def test_a_set_value_nested_deep_is_one_error_line(tmp_path, capsys, depth):
    with pytest.raises(ScenarioError, match="--set kp"):
        parse_overrides([f"kp={deep(depth)}"])
    code = main(["run", "paper-4.1-obstacle", "--set", f"kp={deep(depth)}", "--out", str(tmp_path / "o")])
    assert "kp" in one_error_line(capsys, code)


def test_a_python_override_or_config_nested_deep_is_refused_naming_the_key():
    nested: list = [1.0]
    for _ in range(DEEP):
        nested = [nested]
    with pytest.raises(ScenarioError, match="kp"):
        load_scenario("paper-4.1-obstacle", kp=nested)
    sc = load_scenario("paper-4.1-obstacle")
    with pytest.raises(ScenarioError, match="weights"):
        sc.config.replace(weights=nested)
    with pytest.raises(ScenarioError, match="search.gain_range"):
        sc.config.replace(**{"search.gain_range": nested})
    with pytest.raises(ScenarioError, match="search.gain_range"):
        load_scenario("paper-4.1-obstacle", **{"search.gain_range": nested})
    with pytest.raises(ScenarioError, match=r"search\.gain_range"):
        type(sc.config).from_dict({**sc.config.to_dict(), "search": {"gain_range": nested}})


def test_a_sweep_file_nested_deep_is_one_error_line(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(f'scenario = "paper-4.1-obstacle"\n[axes]\nseed = [0]\nkp = {deep()}\n')
    with pytest.raises(ScenarioError, match="s.toml"):
        load_sweep(f)
    assert "s.toml" in one_error_line(capsys, main(["sweep", str(f), "--out", str(tmp_path / "o")]))
    g = tmp_path / "t.toml"  # within TOML's reach but deeper than any setting
    g.write_text(f'scenario = "paper-4.1-obstacle"\n[axes]\nseed = [0]\nkp = {deep(40)}\n')
    with pytest.raises(ScenarioError, match=r"t.toml.*axes\.kp.*nests"):
        load_sweep(g)


def test_a_result_json_nested_deep_is_refused(run):
    doc = (run / "result.json").read_text()
    (run / "result.json").write_text(doc.replace('"seed": 0', f'"seed": 0, "extra": {deep()}', 1))
    with pytest.raises(UnderactuatedError, match="result.json"):
        load_result(run)


# ---------------------------------------------------------------------------- 3. overflowing numbers
SCALARS = [
    "terminal_weight",
    "penalty",
    "path_penalty",
    "path_tolerance",
    "clearance_margin",
    "dt",
    "singular_tol",
    "replay_tolerance",
    "final_tolerance",
    "rest_tolerance",
]
LISTS = ["weights", "kp", "kv", "x0", "goal", "torque_limit"]


@pytest.mark.parametrize("value", [1e308, -1e308, 1e300])
@pytest.mark.parametrize("key", SCALARS + LISTS)
def test_a_setting_that_would_overflow_is_refused_before_the_search(key, value):
    v = [value] * 6 if key in LISTS else value
    if key in ("kp", "kv"):
        v = [value] * 3
    with pytest.raises(ScenarioError, match=key):
        load_scenario("paper-4.1-obstacle", **{key: v})


def test_huge_weights_are_refused_through_the_cli(tmp_path, capsys):
    code = main(["run", "paper-4.1-obstacle", "--set", "weights=[1e308, 1, 1, 1, 1, 1]", "--out", str(tmp_path)])
    assert "WEIGHT_MAX" in one_error_line(capsys, code)


def test_a_negative_weight_is_refused():
    with pytest.raises(ScenarioError, match="weights"):
        load_scenario("paper-4.1-obstacle", weights=[1e4, 1e4, -1.0, 100, 100, 100])


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_scenario_is_within_the_bounds(name):
    load_scenario(name)


@pytest.mark.parametrize("exc", [RecursionError("maximum recursion depth exceeded"), OverflowError("x"), MemoryError()])
def test_main_turns_what_escapes_a_command_into_one_line(monkeypatch, capsys, exc):
    import argparse

    import underactuated.cli as cli

    def boom(args):
        raise exc

    def parser():
        p = argparse.ArgumentParser(prog="underactuated")
        sub = p.add_subparsers(dest="command")
        sub.add_parser("scenarios").set_defaults(func=boom)
        return p

    monkeypatch.setattr(cli, "build_parser", parser)
    assert type(exc).__name__ in one_error_line(capsys, main(["scenarios"]))


# ---------------------------------------------------------------------------- 4. checkpoints
@pytest.fixture(scope="module")
def ckpt(tmp_path_factory):
    sc = load_scenario("paper-4.1-obstacle", T=1.0, segments=4, population=4, generations=2, checkpoint_every=1)
    out = tmp_path_factory.mktemp("ckpt")

    class Stop(Exception):
        pass

    def stop(line):
        if line.generation >= 1:
            raise Stop

    with pytest.raises(Stop):
        search.optimize(sc, seed=0, checkpoint_dir=out, callback=stop, progress=False)
    doc = json.loads((out / checkpoint.FILE).read_text())
    checkpoint.load(out / checkpoint.FILE, sc, 0)  # the untampered checkpoint loads
    return sc, doc


FIELDS = [
    ("seed",),
    ("generation",),
    ("n_eval",),
    ("rollouts",),
    ("diverged",),
    ("elapsed",),
    ("config",),
    ("rng",),
    ("history",),
    ("history", 0),
    ("history", 0, "generation"),
    ("history", 0, "evaluations"),
    ("history", 0, "best_fitness"),
    ("history", 0, "best_objective"),
    ("history", 0, "best_violation"),
    ("history", 0, "feasible_fraction"),
    ("history", 0, "stage"),
    ("population",),
    ("population", "X", 0, 0),
    ("population", "F", 0, 0),
    ("population", "CV", 0, 0),
    ("population", "n_gen", 0),
    ("population", "n_iter", 0),
    ("population", "evaluated"),
]
BAD = ["x", math.nan, math.inf, True, {"a": 1}, "DEEP"]


def _tampered(doc, field, value):
    doc = json.loads(json.dumps(doc))
    target = doc
    for k in field[:-1]:
        target = target[k]
    target[field[-1]] = value
    return doc


def _write(path: Path, doc) -> None:
    text = json.dumps(doc, allow_nan=True)
    path.write_text(text.replace('"DEEP"', deep()))


@pytest.mark.parametrize("value", BAD, ids=repr)
@pytest.mark.parametrize("field", FIELDS, ids=lambda f: ".".join(map(str, f)))
def test_a_tampered_checkpoint_field_is_refused_naming_it(ckpt, tmp_path, field, value):
    sc, doc = ckpt
    path = tmp_path / checkpoint.FILE
    _write(path, _tampered(doc, field, value))
    if field[1:2] == ("CV",) and value == math.inf:  # an unbounded violation is one pymoo can have
        checkpoint.load(path, sc, 0)
        return
    with pytest.raises(UnderactuatedError, match="checkpoint .*(corrupt|another run)"):
        checkpoint.load(path, sc, 0)


@pytest.mark.parametrize(
    "field, value",
    [
        (("elapsed",), -1.0),
        (("elapsed",), 1e308),
        (("n_eval",), -1),
        (("rollouts",), -5),
        (("generation",), 10**6),
        (("history", 0, "best_violation"), -1.0),
        (("history", 0, "feasible_fraction"), 2.0),
        (("history", 0, "evaluations"), -1),
        (("history", 0, "best_fitness"), "0.5"),
        (("population", "n_gen", 0), -1),
        (("population", "rank", 0), -1),
        (("population", "CV", 0, 0), -1.0),
        (("population", "F", 0, 0), 1e400),
    ],
    ids=repr,
)
def test_a_checkpoint_value_out_of_range_is_refused(ckpt, tmp_path, field, value):
    sc, doc = ckpt
    path = tmp_path / checkpoint.FILE
    _write(path, _tampered(doc, field, value))
    with pytest.raises(UnderactuatedError, match=f"corrupt .*{field[-1] if isinstance(field[-1], str) else ''}"):
        checkpoint.load(path, sc, 0)


def test_a_checkpoint_nested_deep_is_one_error_line_through_run_resume(ckpt, run, capsys):
    sc, doc = ckpt
    (run / "result.json").unlink()
    _write(run / checkpoint.FILE, _tampered(doc, ("rng", "extra"), "DEEP"))
    code = main(["run", str(run), "--resume"])
    one_error_line(capsys, code)


# ---------------------------------------------------------------------------- 5. sweep cells
@pytest.fixture(scope="module")
def cell():
    (c,) = cells(
        load_sweep({"scenario": "paper-4.1-obstacle", "set": {"T": 2.0, "segments": 4}, "axes": {"seed": [0]}})
    )
    return c


def test_planted_metric_keys_do_not_overwrite_the_rows_own_columns(cell, saved):
    doc = json.loads((saved / "result.json").read_text())
    planted = {"status": "ok", "error": None, "seed": 99, "run_dir": "/etc", "cell": "x", "axis.seed": 7}
    doc["metrics"].update(planted, n_joints=50, genes=[9], real_genes=[0.5])
    row = cell_row(cell, saved, doc, status="failed", error="boom")
    assert row["status"] == "failed" and row["error"] == "boom" and row["seed"] == cell.seed
    assert row["run_dir"] == str(saved) and row["cell"] == cell.dirname and row["axis.seed"] == 0
    assert row["genes"] == [0, 1, 2, 0] and row["real_genes"] is None and row["n_joints"] == 3
    assert row["final_error"] == doc["metrics"]["final_error"]


@pytest.mark.parametrize(
    "key, value",
    [
        ("final_error", "0.1"),
        ("E", [1]),
        ("feasible", "yes"),
        ("switches", 1.5),
        ("wall_time_s", -1),
        ("final_q", "q"),
        ("min_clearance", "far"),
    ],
)
def test_a_row_refuses_metrics_of_the_wrong_type(saved, key, value):
    doc = json.loads((saved / "result.json").read_text())
    doc["metrics"][key] = value
    with pytest.raises(UnderactuatedError, match=f"metrics.{key}"):
        doc_columns(doc)


def test_a_row_keeps_an_overflowed_metric_as_null(saved):
    doc = json.loads((saved / "result.json").read_text())
    doc["metrics"]["E"] = None
    assert doc_columns(doc)["E"] is None


def _cell_dir(cell, saved, tmp_path) -> Path:
    d = Path(shutil.copytree(saved, tmp_path / "cells" / cell.dirname))
    (d / "cell.json").write_text(json.dumps({"key": cell.key}))
    return d


def test_a_real_cell_result_counts_as_complete(cell, saved, tmp_path):
    assert complete(_cell_dir(cell, saved, tmp_path), cell) is not None


@pytest.mark.parametrize(
    "tamper",
    [
        "junk npz",
        "npz without tau",
        "huge q header",
        "nan fitness",
        "string final_error",
        "no genes",
        "bad config",
        "deep result.json",
    ],
)
def test_a_planted_cell_does_not_count_as_complete(cell, saved, tmp_path, tamper):
    d = _cell_dir(cell, saved, tmp_path)
    doc = json.loads((d / "result.json").read_text())
    npz = d / "trajectory.npz"
    if tamper == "junk npz":
        npz.write_bytes(b"not a zip")
    elif tamper == "npz without tau":
        with zipfile.ZipFile(npz) as zf:
            kept = {i.filename: zf.read(i) for i in zf.infolist() if i.filename != "tau.npy"}
        with zipfile.ZipFile(npz, "w") as zf:
            for k, v in kept.items():
                zf.writestr(k, v)
    elif tamper == "huge q header":
        _replace_members(npz, {"q.npy": _npy_header((10**9, 3))})
    elif tamper == "nan fitness":
        doc["metrics"]["fitness"] = math.nan
    elif tamper == "string final_error":
        doc["metrics"]["final_error"] = "small"
    elif tamper == "no genes":
        del doc["genes"]
    elif tamper == "bad config":
        doc["config"]["weights"] = [1e308] * 6
    text = json.dumps(doc, allow_nan=True)
    if tamper == "deep result.json":
        text = text.replace('"seed": 0', f'"seed": 0, "x": {deep()}', 1)
    (d / "result.json").write_text(text)
    assert complete(d, cell) is None


def _sweep_folder(tmp_path: Path, rows: list[str]) -> Path:
    out = tmp_path / "sw"
    out.mkdir()
    (out / "sweep.json").write_text(json.dumps({"spec": {"axes": ["seed"]}}))
    (out / "table.jsonl").write_text("".join(r + "\n" for r in rows))
    return out


def _row(**over) -> str:
    from underactuated.sweep.table import ROW_HEAD

    row = {k: None for k in ROW_HEAD}
    row.update({"status": "ok", "final_error": 0.1, "E": 1.0, "feasible": True, "switches": 1, "wall_time_s": 1.0})
    row.update(over)
    return json.dumps(row)


def test_a_sweep_table_reads_back_its_rows(tmp_path):
    from underactuated.sweep import read_table

    assert read_table(_sweep_folder(tmp_path, [_row()])).rows[0]["final_error"] == 0.1


@pytest.mark.parametrize(
    "line, match",
    [
        (deep(), "holds no finished sweep|nests"),
        ("[1, 2]", "line 1: a row must be an object"),
        (_row(final_error="small"), "line 1: final_error"),
        (_row(status="great"), "line 1: status"),
        (_row(feasible="yes"), "line 1: feasible"),
    ],
    ids=["deep", "list", "string metric", "status", "feasible"],
)
def test_a_tampered_sweep_table_is_refused_naming_the_line(tmp_path, line, match):
    from underactuated.sweep import read_table

    with pytest.raises(UnderactuatedError, match=match):
        read_table(_sweep_folder(tmp_path, [line]))


STAGES = {
    "next": 1,
    "genes": [0, 1, 2, 0],
    "reals": None,
    "log": [{"stage": "ga", "rollouts": 8, "fitness": 1.0}],
    "ga_stopped": "callback",
}


@pytest.mark.parametrize(
    "field, value",
    [
        (("next",), 0),
        (("next",), True),
        (("genes",), [True, 1, 2, 0]),
        (("genes",), ["0", 1, 2, 0]),
        (("genes",), [0, 1, 2]),
        (("genes", 0), math.nan),
        (("reals",), [0.5]),
        (("log", 0, "fitness"), math.nan),
        (("log", 0, "fitness"), "1.0"),
        (("log", 0, "rollouts"), -1),
        (("log", 0, "stage"), "cmaes"),
        (("log",), "DEEP"),
    ],
    ids=repr,
)
def test_a_tampered_stage_block_is_refused(ckpt, tmp_path, field, value):
    sc, doc = ckpt
    path = tmp_path / checkpoint.FILE
    _write(path, {**doc, "stages": STAGES})
    assert checkpoint.load(path, sc, 0)["stages"]["genes"].tolist() == [0, 1, 2, 0]
    _write(path, _tampered({**doc, "stages": STAGES}, ("stages", *field), value))
    with pytest.raises(UnderactuatedError, match="checkpoint .*corrupt"):
        checkpoint.load(path, sc, 0)
