"""Command line: ``underactuated generate | info | ...`` (also ``python -m underactuated``)."""

from __future__ import annotations

import argparse
import contextlib
import logging
import shlex
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn

from .exceptions import EngineMismatch, RunInterrupted, UnderactuatedError


def _floats(text: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number or a comma list of numbers") from None


def _vectors(text: str) -> str | list[Any]:
    """``--axes``/``--directions``: comma-separated letters (``z,y,y,x``), one triple (``0,0,1``)
    or semicolon-separated triples (``0,0,1;0,1,0``); the spec checks the values."""
    def number(part: str) -> bool:
        try:
            float(part)
        except ValueError:
            return False
        return True

    def triple(part: str) -> list[float]:
        if not all(number(x) for x in part.split(",")):
            raise argparse.ArgumentTypeError(f"{part.strip()!r} in {text!r} is not a comma list of numbers "
                                             "(give letters as z,y,x or triples as \"0,0,1;0,1,0\")")
        return [float(x) for x in part.split(",")]

    if ";" in text:
        return [triple(p) if "," in p else p.strip() for p in text.split(";")]
    parts = [p.strip() for p in text.split(",")]
    if len(parts) == 1:
        return parts[0]
    return triple(text) if any(number(p) for p in parts) else parts  # numbers: one triple for all


def _joints(text: str) -> list[str | int]:
    return [int(x) if x.strip().lstrip("-").isdigit() else x.strip() for x in text.split(",") if x.strip()]


def _cmd_generate(args: argparse.Namespace) -> int:
    from .robot.spec import MAX_LINKS, ArmSpec
    from .robot.urdf import generate_urdf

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


def _cmd_info(args: argparse.Namespace) -> int:
    from .robot.model import Arm
    from .scenario import ERD_PREFIX

    source = args.source
    if not source.startswith(ERD_PREFIX) and not Path(source).exists():
        from .robot.registry import names

        try:
            from example_robot_data.robots_loader import ROBOTS
        except ImportError:  # pragma: no cover - a dependency
            ROBOTS = {}
        if source not in names() and source in ROBOTS:
            source = ERD_PREFIX + source  # not shipped here, but an example-robot-data robot
    if source.startswith(ERD_PREFIX):
        arm = Arm.from_example_robot_data(source[len(ERD_PREFIX):], passive=args.passive)
    else:
        arm = Arm.from_urdf(source, passive=args.passive, package_dirs=args.package_dir or None)
    print(arm.describe())
    return 0


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from importlib import resources

    from .exceptions import UnknownName
    from .scenario import builtin_names, load_scenario

    if args.show is not None:  # the built-in's TOML: a template to copy and edit
        if args.show not in builtin_names():
            raise UnknownName("scenario", args.show, builtin_names())
        text = (resources.files("underactuated") / "scenarios" / f"{args.show}.toml").read_text(encoding="utf-8")
        sys.stdout.write(f"# underactuated scenarios --show {args.show} > my_task.toml; every key: "
                         "docs/scenario-files.md\n" + text)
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


def _cmd_run(args: argparse.Namespace) -> int:
    with _log_to_stderr(args.quiet):
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    from .rundir import check_output_dir, safe_run_name
    from .runner import run_into
    from .scenario import load_scenario, parse_overrides
    from .search import MAX_MEMORY, MAX_RK4_STEPS, check_work

    scenario = load_scenario(args.scenario, **parse_overrides(args.set))
    if not args.no_limits:
        check_work(scenario)  # before the output directory is touched
    if args.html:  # the page is made with the result: refuse now one that cannot be made
        from .viz import check_playback

        check_playback(scenario.T)
    seed = scenario.seed if args.seed is None else args.seed  # checked by optimize, before any work
    out = Path(args.out) if args.out else Path("runs") / f"{safe_run_name(scenario.name)}-seed{seed}"
    check_output_dir(out, force=args.force, resume=args.resume)
    show = None if not args.quiet else False
    print(
        f"running {scenario.name}: {scenario.arm.n} joints, {scenario.n_psc} PSCs, K = {scenario.segments}, "
        f"population {scenario.population} x {scenario.generations} generations, seed {seed} -> {out}"
    )
    try:  # under RunLock(out): one run per directory, for the whole run
        result = run_into(scenario, out, seed=seed, resume=args.resume, progress=show,
                          limits=None if args.no_limits else (MAX_RK4_STEPS, MAX_MEMORY),
                          time_limit=args.time_limit, stagnation=args.stagnation,
                          figures=not args.no_figures, html=args.html)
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
    fmt = lambda x: "null" if x is None else f"{x:.4g}"  # noqa: E731
    print(
        f"final q {[round(x, 4) for x in m['final_q']]}  final error {m['final_error']:.4g} rad  "
        f"min clearance {fmt(m['min_clearance'])} m  max path deviation {fmt(m['max_path_deviation'])} m  "
        f"feasible {m['feasible']}  {m['rollouts']} rollouts in {m['wall_time_s']:.1f} s"
    )
    print(f"wrote {out / 'result.json'}")
    if m["effort_exceeded"]:
        peaks = ", ".join(f"{j} {m['peak_torque'][arm.joint_names.index(j)]:.3g} > "
                          f"{m['effort_limit'][arm.joint_names.index(j)]:g} N m" for j in m["effort_exceeded"])
        print(f"underactuated run: warning: the plan's peak torque exceeds the URDF effort limit ({peaks}); "
              "set torque_limit = \"urdf\" to saturate at it", file=sys.stderr)
    if not m["feasible"]:  # exit code 1: the run finished but found nothing that meets the task
        why = "; ".join(m["infeasible_reasons"]) or "it violates a constraint of the task"
        print(f"underactuated run: no feasible sequence found: the best one is infeasible ({why}; min clearance "
              f"{fmt(m['min_clearance'])} m, max path deviation {fmt(m['max_path_deviation'])} m, final error "
              f"{m['final_error']:.4g} rad)", file=sys.stderr)
        return 1
    return 0


def _cmd_polish(args: argparse.Namespace) -> int:
    with _log_to_stderr(args.quiet):
        return _polish(args)


def _polish_settings(items: list[str]) -> Any:
    """``--set key=value`` items as ``PolishSettings`` (values read as TOML; unknown keys named)."""
    import dataclasses

    from .exceptions import PolishError
    from .oc import PolishSettings
    from .scenario import parse_overrides

    values = parse_overrides(items)
    known = {f.name for f in dataclasses.fields(PolishSettings)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise PolishError(f"unknown polish setting(s) {', '.join(unknown)}; allowed: {', '.join(sorted(known))}")
    return PolishSettings(**values)


def _polish(args: argparse.Namespace) -> int:
    from .oc import polish as run_polish
    from .oc import require_crocoddyl, save_polished
    from .results import Result

    settings = _polish_settings(args.set)  # bad settings before anything is loaded
    require_crocoddyl()  # and a missing or broken crocoddyl, before the run is read
    run_dir = Path(args.run_dir)
    result = Result.load(run_dir)
    out = Path(args.out) if args.out else run_dir / "polished"
    if (out / "polish.json").exists() and not args.force:
        raise UnderactuatedError(f"{out / 'polish.json'} exists; pass --force to replace it")
    print(f"polishing {run_dir} ({result.scenario.name}, seed {result.seed}) by optimal control -> {out}")
    polished = run_polish(result, settings)
    save_polished(polished, result, out, force=True, figures=not args.no_figures, html=args.html,
                  source=str(run_dir))
    m, sw = polished.metrics, result.metrics
    fmt = lambda x: "null" if x is None else f"{x:.3g}"  # noqa: E731
    print(f"switching: final error {fmt(sw.get('final_error'))} rad, |qd(T)| {fmt(sw.get('final_velocity_max'))} "
          f"rad/s, clearance {fmt(sw.get('min_clearance'))} m, path deviation {fmt(sw.get('max_path_deviation'))} m")
    print(f"polished:  final error {fmt(m['final_error'])} rad, |qd(T)| {fmt(m['final_velocity_max'])} rad/s, "
          f"clearance {fmt(m['min_clearance'])} m, path deviation {fmt(m['max_path_deviation'])} m, "
          f"{polished.iterations} FDDP iterations in {polished.wall_time_s:.1f} s; replayed at dt/"
          f"{m['substeps']}: final error {fmt(m['fine']['final_error'])} rad, state gap {m['integration_gap']:.2g}")
    print(f"wrote {out / 'polish.json'}")
    if not polished.converged:  # exit code 1: the best iterate is saved, flagged as not converged
        last = polished.stages[-1]
        print(f"underactuated polish: FDDP did not converge (last stage ended by {last.reason} after "
              f"{last.iterations} iterations); the saved controller is its best iterate, converged = false",
              file=sys.stderr)
        return 1
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep import axis_sizes, cells, default_out, load_sweep, sweep

    if args.workers is not None and args.scheduler:
        raise UnderactuatedError("--workers sizes the local cluster: leave it out with --scheduler")
    if args.workers is not None and args.workers < 1:
        raise UnderactuatedError(f"--workers {args.workers}: at least 1 worker process")
    spec = load_sweep(args.sweep)
    todo = cells(spec)  # every axis value checked before anything starts
    out = Path(args.out) if args.out else default_out(spec)
    where = f"the scheduler at {args.scheduler}" if args.scheduler else (
        "a local cluster of one worker per core" if args.workers is None else
        f"a local cluster of {args.workers} worker{'s' if args.workers > 1 else ''}")
    print(f"sweep {spec.name}: {len(todo)} cells ({', '.join(f'{k} {n}' for k, n in axis_sizes(spec, todo))}"
          f"{', zipped' if spec.mode == 'zip' else ''}) on {where} -> {out}", flush=True)
    if args.dry_run:
        for c in todo:
            print(f"  {c.index:>4}  {c.dirname}  {c.label()}")
        return 0
    try:
        table = sweep(spec, out=out, scheduler=args.scheduler, workers=args.workers, progress=not args.quiet,
                      connect_timeout=args.connect_timeout,
                      todo=todo)
    except KeyboardInterrupt:
        again = ["underactuated", "sweep", args.sweep, "--out", str(out)]
        again += ["--scheduler", args.scheduler] if args.scheduler else []
        again += ["--workers", str(args.workers)] if args.workers is not None else []
        print(f"underactuated sweep: interrupted; finished cells are kept in {out}/cells; continue with: "
              f"{shlex.join(again)}", file=sys.stderr)
        return 130
    failed = table.failed()
    print(f"{len(table.ok())} cells ok, {len(failed)} failed; wrote {out / 'table.csv'}, table.jsonl, table.md")
    for r in failed:
        print(f"underactuated sweep: cell {r['cell']} failed: {r['error']}", file=sys.stderr)
    return 1 if failed else 0


def _cmd_bench(args: argparse.Namespace) -> int:
    import json
    from importlib import util

    if util.find_spec("underactuated.bench") is None:  # the wheel leaves the benchmark out
        raise UnderactuatedError("underactuated bench measures a source checkout: the installed package has no "
                                 "benchmark; run it from a clone of the repository (python -m pip install -e . "
                                 "there, then underactuated bench)")
    from . import bench  # the numba, Pinocchio and closed-form paths: loaded only for this command

    report = bench.run(quick=args.quick)
    print(json.dumps(report, indent=2) if args.json else bench.format_report(report))
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    """``show RESULT_DIR [--html FILE]``: write the saved result's static animation to FILE (no
    server), or play it in a loop in a viewer on 127.0.0.1, print its URL at once and keep the
    server for ``--hold`` seconds (default: until Ctrl-C)."""
    from .results import load_result
    from .rundir import check_outside_run_files
    from .viz import export_html

    if args.html is not None:  # never over a file of the run (result.json, trajectory.npz, ...)
        check_outside_run_files(args.result_dir, args.html)
    if args.movie is not None:
        check_outside_run_files(args.result_dir, args.movie)
    if (Path(args.result_dir) / "polish.json").exists():  # a polished directory: both motions
        return _show_polished(args)
    result = load_result(args.result_dir)
    if args.movie is not None:  # no browser, no server: a GIF or MP4 file
        from .viz.plots import animate_motion

        print(f"wrote {animate_motion(result, args.movie, fps=args.fps, speed=args.speed)}")
        return 0
    if args.html is not None:
        out = export_html(result, args.html, speed=args.speed, loop=False)
        print(f"wrote {out}")
        return 0
    return _play(args, result)


def _play(args: argparse.Namespace, motion: Any, scenario: Any = None) -> int:
    """Play ``motion`` (a result or a trajectory) in a loop in a viewer on 127.0.0.1, print its
    URL and keep the server for ``--hold`` seconds (default: until Ctrl-C)."""
    import time

    from .viz import Viewer

    with Viewer() as viewer:
        viewer.animate(motion, args.speed, scenario=scenario, loop=True)
        print(f"viewer: {viewer.url}  (Ctrl-C to stop)", flush=True)
        with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C ends the show, then the viewer closes
            if args.hold is None:
                viewer.wait()
            else:
                time.sleep(max(0.0, float(args.hold)))
    return 0


def _show_polished(args: argparse.Namespace) -> int:
    """``show RUN_DIR/polished``: the switching motion, then the polished one (no movie)."""
    from .oc import load_both
    from .viz import export_html

    if args.movie is not None:
        raise UnderactuatedError("--movie draws a switching run; for a polished directory use --html or the viewer")
    result, both = load_both(args.result_dir)
    if args.html is not None:
        title = f"{result.scenario.name} (seed {result.seed}): the switching motion, then its optimal-control polish"
        print(f"wrote {export_html(both, args.html, scenario=result.scenario, speed=args.speed, title=title)}")
        return 0
    return _play(args, both, scenario=result.scenario)


class _Help(argparse.HelpFormatter):
    """Help that shows each option's default (unless the text already says it, or there is none)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        d = action.default
        empty = d is None or d is False or d is argparse.SUPPRESS or d == []
        if "(default" in text or empty or not action.option_strings:
            return text
        value = ",".join(map(str, d)) if isinstance(d, list) else str(d)
        return f"{text} (default: {value.replace('%', '%%')})"


class _Parser(argparse.ArgumentParser):
    """argparse with the CLI's failure contract: a bad argument is one line ``PROG: error: ...``
    (naming where the usage is), exit code 2; help shows the defaults."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _Help)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (usage: {self.prog} -h)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="underactuated",
        description="Plan and track motions of underactuated arms by switching partly stable controllers.",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"underactuated {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    g = sub.add_parser("generate", help="write the URDF of an n-link arm (planar unless --axes/--directions say)")
    g.add_argument("--links", type=int, required=True, help="number of links n >= 2")
    g.add_argument(
        "--passive",
        type=_joints,
        required=True,
        help="passive joints: names (joint3) or 0-based indices, comma separated",
    )
    g.add_argument("--length", type=_floats, default=[0.3], help="link length(s), m (one value or n)")
    g.add_argument("--mass", type=_floats, default=[0.3], help="link mass(es), kg")
    g.add_argument(
        "--com",
        type=_floats,
        default=None,
        help="COM distance(s) from the joint, m (default: mid-link)",
    )
    g.add_argument("--inertia", type=_floats, default=None, help="izz about the COM, kg m² (default: rod m l²/12)")
    g.add_argument("--damping", type=_floats, default=None, help="viscous joint damping, N m s/rad")
    g.add_argument("--friction", type=_floats, default=None, help="Coulomb joint friction, N m")
    g.add_argument("--effort", type=_floats, default=None, help="effort limit of active joints, N m")
    g.add_argument("--radius", type=_floats, default=None, help="link radius (capsule), m")
    g.add_argument("--plane", choices=["horizontal", "vertical"], default="horizontal",
                   help="the base orientation. horizontal: the base is the world, gravity -z (along the default "
                        "z axes: no effect); vertical: the base turned so gravity lies in the default plane of motion")
    g.add_argument("--axes", type=_vectors, default=None,
                   help="joint axes, each in its joint's frame: letters x, y, z, -x, -y, -z (z,y,y,x) or triples "
                        "(\"0,0,1;0,1,0\"); one for all or one per joint; a value starting with '-' needs '=' "
                        "(--axes=-y,z) (default: z, the planar arm)")
    g.add_argument("--directions", type=_vectors, default=None,
                   help="link directions, each in its link's frame, given like --axes (default: x)")
    g.add_argument("--gravity", type=float, default=9.81, help="gravity magnitude, m/s²")
    g.add_argument("--name", default="arm", help="robot name")
    g.add_argument("-o", "--output", default=None, help="output URDF file (default: stdout)")
    g.add_argument("--spec-out", default=None, help="also write the spec as JSON")
    g.set_defaults(func=_cmd_generate)

    i = sub.add_parser("info", help="print an arm's joints, active/passive split, masses and PSC count")
    i.add_argument("source", help="URDF file, shipped robot name, or example-robot-data robot (ur5, "
                                  "example-robot-data:ur5)")
    i.add_argument("--passive", type=_joints, default=None, help="override the passive joints")
    i.add_argument("--package-dir", action="append", default=[], metavar="DIR",
                   help="a folder where package:// meshes are looked up (repeatable)")
    i.set_defaults(func=_cmd_info)

    s = sub.add_parser("scenarios", help="list the built-in scenarios, or print one as a template TOML")
    s.add_argument("--show", default=None, metavar="NAME", help="print this built-in's TOML (a template to edit)")
    s.set_defaults(func=_cmd_scenarios)

    r = sub.add_parser("run", help="find the switching sequence of a scenario with the GA and save the result")
    r.add_argument("scenario", help="built-in scenario name (see 'scenarios') or a TOML file")
    r.add_argument("--out", default=None, help="run directory (default: runs/SCENARIO-seedS)")
    r.add_argument("--seed", type=int, default=None, help="GA seed (default: the scenario's)")
    r.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario setting, e.g. --set segments=20 --set generations=50",
    )
    r.add_argument("--force", action="store_true", help="write into an existing run directory")
    r.add_argument("--resume", action="store_true", help="continue the run from its checkpoint")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    r.add_argument("--html", action="store_true", help="also write DIR/animation.html (self-contained)")
    r.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                   help="end the GA after this much search time and skip later stages (metrics.stopped)")
    r.add_argument("--stagnation", type=int, default=None, metavar="N",
                   help="end the GA when its best has not improved for N generations")
    r.add_argument("--no-limits", action="store_true",
                   help="run even beyond the work and memory limits (search.MAX_RK4_STEPS, MAX_MEMORY)")
    r.set_defaults(func=_cmd_run)

    po = sub.add_parser("polish", help="turn a saved switching run into a feedback controller by optimal control "
                                       "(crocoddyl, the [oc] extra) and save it beside the run")
    po.add_argument("run_dir", help="a run directory written by 'run'")
    po.add_argument("--out", default=None, help="output directory (default RUN_DIR/polished)")
    po.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a polish setting (oc.PolishSettings), e.g. --set max_iterations=100 "
                         "--set 'terminal_weights=[1e2, 1e4]'; repeatable")
    po.add_argument("--force", action="store_true", help="replace an existing polish.json in the output directory")
    po.add_argument("--no-figures", action="store_true", help="skip the comparison figures")
    po.add_argument("--html", action="store_true",
                    help="also write animation.html: the switching motion, then the polished one (meshcat, offline)")
    po.add_argument("--quiet", action="store_true", help="no progress log on stderr")
    po.set_defaults(func=_cmd_polish)

    sw = sub.add_parser("sweep", help="run a scenario over seeds, settings and arms on Dask (a sweep TOML)")
    sw.add_argument("sweep", help="sweep file (TOML: scenario, [set], [axes]; see the sweep module doc)")
    sw.add_argument("--out", default=None, help="sweep folder (default: sweeps/NAME); complete cells are kept")
    sw.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="a running Dask scheduler, e.g. tcp://10.0.0.1:8786 (default: an embedded local cluster)")
    sw.add_argument("--connect-timeout", type=float, default=10.0, metavar="SECONDS",
                    help="how long to wait for --scheduler before giving up")
    sw.add_argument("--workers", type=int, default=None, help="worker processes of the local cluster (default: cores)")
    sw.add_argument("--dry-run", action="store_true", help="list the cells and stop")
    sw.add_argument("--quiet", action="store_true", help="no progress lines (the log still has them)")
    sw.set_defaults(func=_cmd_sweep)

    b = sub.add_parser("bench", help="rollouts/s of the naive, batched and compiled paths, side by side")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--quick", action="store_true", help="a seconds-long smoke version")
    b.set_defaults(func=_cmd_bench)

    w = sub.add_parser("show", help="animate a saved result in meshcat (prints the URL) or write an HTML file")
    w.add_argument("result_dir", help="a run directory written by 'run' (or its polished/ folder: both motions)")
    w.add_argument("--html", default=None, metavar="FILE", help="write a self-contained HTML animation instead")
    w.add_argument("--movie", default=None, metavar="FILE.gif|FILE.mp4",
                   help="write the motion as a GIF (or an MP4, with ffmpeg) instead, without a browser")
    w.add_argument("--fps", type=float, default=20.0, help="frames per second of --movie")
    w.add_argument("--speed", type=float, default=1.0, help="playback speed (1 = real time)")
    w.add_argument("--hold", type=float, default=None, help="keep the viewer this many seconds (default: Ctrl-C)")
    w.set_defaults(func=_cmd_show)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UnderactuatedError as exc:
        print(f"underactuated {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. an output folder that does not exist
        print(f"underactuated {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # outside a search (which stops cleanly by itself)
        print(f"underactuated {args.command}: interrupted", file=sys.stderr)
        return 130
