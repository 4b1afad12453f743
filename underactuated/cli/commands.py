"""The commands of ``underactuated``: one ``cmd_NAME(args) -> exit code`` per subcommand."""

from __future__ import annotations

import argparse
import contextlib
import logging
import shlex
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..exceptions import EngineMismatch, RunInterrupted, Terminated, UnderactuatedError


def cmd_generate(args: argparse.Namespace) -> int:
    from ..robot.spec import MAX_LINKS, ArmSpec
    from ..robot.urdf import generate_urdf

    n = args.links

    def per_link(values: list[float] | None, name: str) -> list[float] | None:
        if values is None:
            return None
        if len(values) not in (1, n):
            raise UnderactuatedError(f"--{name} takes one value or {n} (one per link), got {len(values)}")
        return values * n if len(values) == 1 else values

    if not 2 <= n <= MAX_LINKS:
        raise UnderactuatedError(f"--links {n}: an arm needs 2 to {MAX_LINKS} links (spec.MAX_LINKS)")
    lengths = per_link(args.length, "length") or []  # --length has a default: never None
    spec = ArmSpec(
        lengths=lengths,
        masses=per_link(args.mass, "mass") or [],
        coms=per_link(args.com, "com") or [x / 2.0 for x in lengths],
        passive=args.passive,
        inertias=per_link(args.inertia, "inertia"),
        damping=per_link(args.damping, "damping"),
        friction=per_link(args.friction, "friction"),
        effort=per_link(args.effort, "effort"),
        radius=per_link(args.radius, "radius"),
        plane=args.plane,
        gravity=args.gravity,
        name=args.name,
        axes=args.axes,
        directions=args.directions,
    )
    xml = generate_urdf(spec)
    if args.spec_out:
        spec.save(args.spec_out)
    if args.output in (None, "-"):
        sys.stdout.write(xml)
    else:
        Path(args.output).write_text(xml)
        print(f"wrote {args.output} ({spec.n} links, passive {[f'joint{i + 1}' for i in spec.passive]})")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    from ..robot.model import Arm
    from ..scenario import ERD_PREFIX

    source = args.source
    if not source.startswith(ERD_PREFIX) and not Path(source).exists():
        from ..robot.registry import names

        try:
            from example_robot_data.robots_loader import ROBOTS
        except ImportError:  # pragma: no cover - a dependency
            ROBOTS = {}
        if source not in names() and source in ROBOTS:
            source = ERD_PREFIX + source  # not shipped here, but an example-robot-data robot
    if source.startswith(ERD_PREFIX):
        arm = Arm.from_example_robot_data(source[len(ERD_PREFIX) :], passive=args.passive)
    else:
        arm = Arm.from_urdf(source, passive=args.passive, package_dirs=args.package_dir or None)
    print(arm.describe())
    return 0


def cmd_scenarios(args: argparse.Namespace) -> int:
    from importlib import resources

    from ..exceptions import UnknownName
    from ..scenario import builtin_names, load_scenario

    if args.show is not None:  # the built-in's TOML: a template to copy and edit
        if args.show not in builtin_names():
            raise UnknownName("scenario", args.show, builtin_names())
        text = (resources.files("underactuated") / "scenarios" / f"{args.show}.toml").read_text(encoding="utf-8")
        sys.stdout.write(
            f"# underactuated scenarios --show {args.show} > my_task.toml; every key: docs/scenario-files.md\n" + text
        )
        return 0
    for name in builtin_names():
        sc = load_scenario(name)
        print(f"{name:<22} {sc.description}")
    return 0


@contextlib.contextmanager
def _log_to_stderr(quiet: bool) -> Iterator[None]:
    """Show the library's log lines (``logging.getLogger("underactuated")``: backend, compile,
    progress lines when stderr is not a terminal, stages) on stderr while a command runs."""
    logger = logging.getLogger("underactuated")
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    level = logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.WARNING if quiet else logging.INFO)
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)


def cmd_run(args: argparse.Namespace) -> int:
    with _log_to_stderr(args.quiet):
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    from ..run_record import check_recordable
    from ..rundir import check_output_dir, safe_run_name
    from ..runner import run_into
    from ..scenario import load_scenario, parse_overrides
    from ..search import MAX_MEMORY, MAX_RK4_STEPS, check_work

    run_dir = Path(args.scenario) if Path(args.scenario).is_dir() else None
    if run_dir is not None:  # a run directory: its own config and seed, resumed into itself
        scenario, run_seed = _run_dir_scenario(args, run_dir)
    else:
        scenario, run_seed = load_scenario(args.scenario, **parse_overrides(args.set)), None
    if not args.no_limits:
        check_work(scenario)  # before the output directory is touched
    check_recordable(scenario, figures=not args.no_figures, html=args.html)  # and what its save needs
    if args.html:  # the page is made with the result: refuse now one that cannot be made
        from ..viz import check_playback

        check_playback(scenario.T)
    seed = (scenario.seed if run_seed is None else run_seed) if args.seed is None else args.seed  # checked by optimize
    out = Path(args.out) if args.out else run_dir or Path("runs") / f"{safe_run_name(scenario.name)}-seed{seed}"
    check_output_dir(out, force=args.force, resume=args.resume)
    show = None if not args.quiet else False
    print(
        f"running {scenario.name}: {scenario.arm.n} joints, {scenario.n_psc} PSCs, K = {scenario.segments}, "
        f"population {scenario.population} x {scenario.generations} generations, seed {seed} -> {out}"
    )
    try:  # under RunLock(out): one run per directory, for the whole run
        result = run_into(
            scenario,
            out,
            seed=seed,
            resume=args.resume,
            progress=show,
            limits=None if args.no_limits else (MAX_RK4_STEPS, MAX_MEMORY),
            time_limit=args.time_limit,
            stagnation=args.stagnation,
            figures=not args.no_figures,
            html=args.html,
            csv_layout=args.csv_layout,
        )
    except RunInterrupted as exc:  # one line: where the checkpoint is and how to go on
        again = ["underactuated", "run", args.scenario, "--out", str(out), "--resume"]
        again += ["--seed", str(args.seed)] if args.seed is not None else []
        for item in args.set:
            again += ["--set", item]
        hint = f"; resume with: {shlex.join(again)}" if exc.checkpoint is not None else ""
        print(f"underactuated run: {exc}{hint}", file=sys.stderr)
        return exc.exit_code
    except EngineMismatch as exc:  # run_into kept the finished run for inspection; then fail
        if exc.result is not None:
            print(f"wrote {out / 'result.json'} (its cross_check failed)", file=sys.stderr)
        raise
    m, arm = result.metrics, result.scenario.arm
    metres = _measures(m, ("min clearance", "min_clearance"), ("max path deviation", "max_path_deviation"))
    print(
        "  ".join(
            [f"final q {[round(x, 4) for x in m['final_q']]}", f"final error {m['final_error']:.4g} rad", *metres]
            + [f"feasible {m['feasible']}", f"{m['rollouts']} rollouts in {m['wall_time_s']:.1f} s"]
        )
    )
    print(f"wrote {out / 'result.json'}")
    if m["effort_exceeded"]:
        peaks = ", ".join(
            f"{j} {m['peak_torque'][arm.joint_names.index(j)]:.3g} > "
            f"{m['effort_limit'][arm.joint_names.index(j)]:g} N m"
            for j in m["effort_exceeded"]
        )
        print(
            f"underactuated run: warning: the plan's peak torque exceeds the URDF effort limit ({peaks}); "
            'set torque_limit = "urdf" to saturate at it',
            file=sys.stderr,
        )
    if not m["feasible"]:  # exit code 1: the run finished but found nothing that meets the task
        why = "; ".join(m["infeasible_reasons"]) or "it violates a constraint of the task"
        print(
            f"underactuated run: no feasible sequence found: the best one is infeasible ({why}; "
            + ", ".join([*metres, f"final error {m['final_error']:.4g} rad"])
            + ")",
            file=sys.stderr,
        )
        return 1
    return 0


def _run_dir_scenario(args: argparse.Namespace, run_dir: Path) -> tuple[Any, int]:
    """``run RUN_DIR --resume``: the scenario (``--set`` applied) and seed of the run in ``RUN_DIR``."""
    from ..runner import run_dir_config
    from ..scenario import Scenario, parse_overrides

    if not args.resume:
        raise UnderactuatedError(
            f"{args.scenario!r} is a directory, not a scenario: pass --resume to continue the run it holds "
            "(with --set generations=N to extend a finished one), or give a built-in name or a TOML file"
        )
    if args.out is not None and Path(args.out).resolve() != run_dir.resolve():
        raise UnderactuatedError(
            f"--out {args.out!r}: a run directory resumes into itself ({args.scenario!r}); leave --out out"
        )
    config, seed = run_dir_config(run_dir)
    overrides = parse_overrides(args.set)
    return Scenario.from_config(config.replace(**overrides) if overrides else config), seed


def _measures(m: dict[str, Any], *named: tuple[str, str], spec: str = ".4g") -> list[str]:
    """``["min clearance 0.012 m", ...]``: those of the ``(label, metric)`` in metres the run has
    (no obstacle: no clearance; no path: no path deviation; such metrics are null)."""
    return [f"{label} {m[key]:{spec}} m" for label, key in named if m.get(key) is not None]


def cmd_polish(args: argparse.Namespace) -> int:
    import signal

    received: list[str] = []  # SIGINT / SIGTERM while the run loads: recorded, then exit 130 / 143

    def record(signum: int, frame: Any) -> None:
        received.append(signal.Signals(signum).name)

    record.pending = received  # type: ignore[attr-defined]  # (``oc.Interrupts`` inside takes it up)
    old = {s: signal.signal(s, record) for s in (signal.SIGINT, signal.SIGTERM)}  # (main thread: the CLI's)
    try:
        with _log_to_stderr(args.quiet):
            return _polish(args, received)
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def _loading_stopped(received: list[str]) -> int | None:
    """The exit code of a signal recorded while the polish loads (one line; nothing written), or None."""
    if not received:
        return None
    print(f"underactuated polish: interrupted by {received[0]} while loading the run; nothing written", file=sys.stderr)
    return 143 if received[0] == "SIGTERM" else 130


def _polish_settings(items: list[str]) -> Any:
    """``--set key=value`` items as ``PolishSettings`` (values read as TOML; unknown keys named)."""
    import dataclasses

    from ..exceptions import PolishError, did_you_mean
    from ..oc import PolishSettings
    from ..scenario import parse_overrides

    values = parse_overrides(items)
    known = {f.name for f in dataclasses.fields(PolishSettings)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise PolishError(
            f"unknown polish setting(s) {', '.join(unknown)}; allowed: {', '.join(sorted(known))}"
            + did_you_mean(unknown, known)
        )
    return PolishSettings(**values)


def _polish(args: argparse.Namespace, received: list[str]) -> int:
    from ..oc import Interrupts, PolishInterrupted, describe_contact, require_crocoddyl, save_polished
    from ..oc import polish as run_polish
    from ..results import Result
    from ..rundir import check_polish_out

    settings = _polish_settings(args.set)  # bad settings before anything is loaded
    require_crocoddyl()  # and a missing or broken crocoddyl, before the run is read
    run_dir = Path(args.run_dir)
    if (code := _loading_stopped(received)) is not None:
        return code
    result = Result.load(run_dir)
    out = check_polish_out(Path(args.out) if args.out else run_dir / "polished", run_dir)  # before the solve
    if (out / "polish.json").exists() and not args.force:
        raise UnderactuatedError(f"{out / 'polish.json'} exists; pass --force to replace it")
    if (code := _loading_stopped(received)) is not None:  # (the solve records its own: ``oc.Interrupts``)
        return code
    print(f"polishing {run_dir} ({result.scenario.name}, seed {result.seed}) by optimal control -> {out}")
    try:  # SIGINT / SIGTERM: the solve stops within an iteration; nothing is written
        polished = run_polish(result, settings, trust_cost_terms=args.trust_cost_terms)
    except PolishInterrupted as exc:
        kept = f"; {out / 'polish.json'} is left as it was" if (out / "polish.json").exists() else ""
        print(f"underactuated polish: {exc}; nothing written{kept}", file=sys.stderr)
        return exc.exit_code
    with Interrupts() as interrupts:  # the files are written whole (polish.json last), then the signal counts
        save_polished(  # (force as asked: a polish that another one finished first is refused, not overwritten)
            polished, result, out, force=args.force, figures=not args.no_figures, html=args.html, source=str(run_dir)
        )
    got = interrupts.received or (received[0] if received else None)  # (or between the solve and the save)
    if got is not None:
        print(
            f"underactuated polish: interrupted by {got} while writing; the polish finished and "
            f"{out / 'polish.json'} was written whole",
            file=sys.stderr,
        )
        return 143 if got == "SIGTERM" else 130
    m, sw = polished.metrics, result.metrics
    fmt = lambda x: "null" if x is None else f"{x:.3g}"  # noqa: E731
    metres = (("clearance", "min_clearance"), ("path deviation", "max_path_deviation"))
    print(
        ", ".join(
            [f"switching: final error {fmt(sw.get('final_error'))} rad"]
            + [f"|qd(T)| {fmt(sw.get('final_velocity_max'))} rad/s", *_measures(sw, *metres, spec=".3g")]
        )
    )
    print(
        f"polished:  final error {fmt(m['final_error'])} rad, |qd(T)| {fmt(m['final_velocity_max'])} rad/s, "
        + "".join(f"{part}, " for part in _measures(m, *metres, spec=".3g"))
        + f"{polished.iterations} FDDP iterations in {polished.wall_time_s:.1f} s; replayed at dt/"
        f"{m['substeps']}: final error {fmt(m['fine']['final_error'])} rad, state gap {m['integration_gap']:.2g}"
    )
    print(f"wrote {out / 'polish.json'}")
    contact = m.get("contact")
    if contact is not None:  # exit code 1: the controller is saved, but it hits (or grazes) an obstacle
        margin = result.scenario.config.clearance_margin
        print(f"underactuated polish: the polished controller {describe_contact(contact, margin)}", file=sys.stderr)
    if not polished.converged:  # exit code 1: the best iterate is saved, flagged as not converged
        last = polished.stages[-1]
        print(
            f"underactuated polish: FDDP did not converge (last stage ended by {last.reason} after "
            f"{last.iterations} iterations); the saved controller is its best iterate, converged = false",
            file=sys.stderr,
        )
    return 1 if contact is not None or not polished.converged else 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from ..sweep import SweepInterrupted, axis_sizes, cells, check_scheduler, default_out, load_sweep, sweep

    if args.workers is not None and args.scheduler:
        raise UnderactuatedError("--workers sizes the local cluster: leave it out with --scheduler")
    if args.workers is not None and args.workers < 1:
        raise UnderactuatedError(f"--workers {args.workers}: at least 1 worker process")
    if args.scheduler is not None:
        check_scheduler(args.scheduler)  # a scheme Dask cannot use: before anything is built
    spec = load_sweep(args.sweep)
    todo = cells(spec)  # every axis value checked before anything starts
    out = Path(args.out) if args.out else default_out(spec)
    where = (
        f"the scheduler at {args.scheduler}"
        if args.scheduler
        else (
            "a local cluster of one worker per core"
            if args.workers is None
            else f"a local cluster of {args.workers} worker{'s' if args.workers > 1 else ''}"
        )
    )
    print(
        f"sweep {spec.name}: {len(todo)} cells ({', '.join(f'{k} {n}' for k, n in axis_sizes(spec, todo))}"
        f"{', zipped' if spec.mode == 'zip' else ''}) on {where} -> {out}",
        flush=True,
    )
    if args.dry_run:
        for c in todo:
            print(f"  {c.index:>4}  {c.dirname}  {c.label()}")
        return 0
    try:
        table = sweep(
            spec,
            out=out,
            scheduler=args.scheduler,
            workers=args.workers,
            progress=not args.quiet,
            connect_timeout=args.connect_timeout,
            todo=todo,
        )
    except KeyboardInterrupt as exc:  # SIGINT / SIGTERM (SweepInterrupted: the table written), or a second Ctrl-C
        again = ["underactuated", "sweep", args.sweep, "--out", str(out)]
        again += ["--scheduler", args.scheduler] if args.scheduler else []
        again += ["--workers", str(args.workers)] if args.workers is not None else []
        what = str(exc) if isinstance(exc, SweepInterrupted) else "interrupted"
        print(
            f"underactuated sweep: {what}; finished cells are kept in {out}/cells; continue with: {shlex.join(again)}",
            file=sys.stderr,
        )
        return exc.exit_code if isinstance(exc, SweepInterrupted) else 130
    failed = table.failed()
    print(f"{len(table.ok())} cells ok, {len(failed)} failed; wrote {out / 'table.csv'}, table.jsonl, table.md")
    for r in failed:
        print(f"underactuated sweep: cell {r['cell']} failed: {r['error']}", file=sys.stderr)
    return 1 if failed else 0


def cmd_bench(args: argparse.Namespace) -> int:
    import json
    from importlib import util

    if util.find_spec("underactuated.bench") is None:  # the wheel leaves the benchmark out
        raise UnderactuatedError(
            "underactuated bench measures a source checkout: the installed package has no "
            "benchmark; run it from a clone of the repository (python -m pip install -e . "
            "there, then underactuated bench)"
        )
    from .. import bench  # the numba, Pinocchio and closed-form paths: loaded only for this command

    report = bench.run(quick=args.quick)
    print(json.dumps(report, indent=2) if args.json else bench.format_report(report))
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    """``show RESULT_DIR [--html FILE]``: write the saved result's static animation to FILE (no
    server), or play it in a loop in a viewer on 127.0.0.1, print its URL at once and keep the
    server for ``--hold`` seconds (default: until Ctrl-C)."""
    from ..results import load_result
    from ..rundir import check_not_run_file, check_outside_run_files
    from ..viz import export_html

    for flag, path in (("--html", args.html), ("--movie", args.movie)):
        if path is not None:  # never over a file of a run or a polish (result.json, polish.json, ...)
            check_outside_run_files(args.result_dir, path)
            check_not_run_file(path, f"show {flag} file")
    if (Path(args.result_dir) / "polish.json").exists():  # a polished directory: both motions
        return _show_polished(args)
    result = load_result(args.result_dir)
    if args.movie is not None:  # no browser, no server: a GIF or MP4 file
        print(f"wrote {_write_movie(result, Path(args.movie), fps=args.fps, speed=args.speed)}")
        return 0
    if args.html is not None:
        out = export_html(result, args.html, speed=args.speed, loop=False)
        print(f"wrote {out}")
        return 0
    return _play(args, result)


def _write_movie(result: Any, path: Path, fps: float, speed: float) -> Path:
    """``animate_motion`` into a fresh temporary file beside ``path`` (same suffix: same format),
    then moved into place: a symlink at ``path`` is replaced, never followed, and a failed movie
    leaves the old file as it was."""
    import os
    import secrets

    from ..viz.plots import animate_motion

    tmp = path.parent / f".{path.stem}.{secrets.token_hex(4)}.tmp{path.suffix}"
    try:
        animate_motion(result, tmp, fps=fps, speed=speed)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()
    return path


def _play(args: argparse.Namespace, motion: Any, scenario: Any = None) -> int:
    """Play ``motion`` (a result or a trajectory) in a loop in a viewer on 127.0.0.1, print its
    URL and keep the server for ``--hold`` seconds (default: until Ctrl-C)."""
    import time

    from ..viz import Viewer

    with Viewer() as viewer:
        viewer.animate(motion, args.speed, scenario=scenario, loop=True)
        print(f"viewer: {viewer.url}  (Ctrl-C to stop)", flush=True)
        try:  # Ctrl-C ends the show, then the viewer closes; SIGTERM too, and the CLI exits 143
            if args.hold is None:
                viewer.wait()
            else:
                time.sleep(max(0.0, float(args.hold)))
        except Terminated:
            raise
        except KeyboardInterrupt:
            pass
    return 0


def _show_polished(args: argparse.Namespace) -> int:
    """``show RUN_DIR/polished``: the switching motion, then the polished one (no movie)."""
    from ..oc import load_both
    from ..viz import export_html

    if args.movie is not None:
        raise UnderactuatedError("--movie draws a switching run; for a polished directory use --html or the viewer")
    result, both = load_both(args.result_dir)
    if args.html is not None:
        title = f"{result.scenario.name} (seed {result.seed}): the switching motion, then its optimal-control polish"
        print(f"wrote {export_html(both, args.html, scenario=result.scenario, speed=args.speed, title=title)}")
        return 0
    return _play(args, both, scenario=result.scenario)
