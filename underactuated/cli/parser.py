"""The argument parser of ``underactuated``: every subcommand, its options and their checks."""

from __future__ import annotations

import argparse
from typing import Any, NoReturn

from ..trajectory_csv import CSV_LAYOUTS
from .commands import cmd_bench, cmd_generate, cmd_info, cmd_polish, cmd_run, cmd_scenarios, cmd_show, cmd_sweep
from .replay import cmd_replay
from .robustness import add_parser as add_robustness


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
            raise argparse.ArgumentTypeError(
                f"{part.strip()!r} in {text!r} is not a comma list of numbers "
                '(give letters as z,y,x or triples as "0,0,1;0,1,0")'
            )
        return [float(x) for x in part.split(",")]

    if ";" in text:
        return [triple(p) if "," in p else p.strip() for p in text.split(";")]
    parts = [p.strip() for p in text.split(",")]
    if len(parts) == 1:
        return parts[0]
    return triple(text) if any(number(p) for p in parts) else parts  # numbers: one triple for all


def _joints(text: str) -> list[str | int]:
    return [int(x) if x.strip().lstrip("-").isdigit() else x.strip() for x in text.split(",") if x.strip()]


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
    from .. import __version__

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
    g.add_argument(
        "--plane",
        choices=["horizontal", "vertical"],
        default="horizontal",
        help="the base orientation. horizontal: the base is the world, gravity -z (along the default "
        "z axes: no effect); vertical: the base turned so gravity lies in the default plane of motion",
    )
    g.add_argument(
        "--axes",
        type=_vectors,
        default=None,
        help="joint axes, each in its joint's frame: letters x, y, z, -x, -y, -z (z,y,y,x) or triples "
        "(\"0,0,1;0,1,0\"); one for all or one per joint; a value starting with '-' needs '=' "
        "(--axes=-y,z) (default: z, the planar arm)",
    )
    g.add_argument(
        "--directions",
        type=_vectors,
        default=None,
        help="link directions, each in its link's frame, given like --axes (default: x)",
    )
    g.add_argument("--gravity", type=float, default=9.81, help="gravity magnitude, m/s²")
    g.add_argument("--name", default="arm", help="robot name")
    g.add_argument("-o", "--output", default=None, help="output URDF file (default: stdout)")
    g.add_argument("--spec-out", default=None, help="also write the spec as JSON")
    g.set_defaults(func=cmd_generate)

    i = sub.add_parser("info", help="print an arm's joints, active/passive split, masses and PSC count")
    i.add_argument(
        "source", help="URDF file, shipped robot name, or example-robot-data robot (ur5, example-robot-data:ur5)"
    )
    i.add_argument("--passive", type=_joints, default=None, help="override the passive joints")
    i.add_argument(
        "--package-dir",
        action="append",
        default=[],
        metavar="DIR",
        help="a folder where package:// meshes are looked up (repeatable)",
    )
    i.set_defaults(func=cmd_info)

    s = sub.add_parser("scenarios", help="list the built-in scenarios, or print one as a template TOML")
    s.add_argument("--show", default=None, metavar="NAME", help="print this built-in's TOML (a template to edit)")
    s.set_defaults(func=cmd_scenarios)

    r = sub.add_parser("run", help="find the switching sequence of a scenario with the GA and save the result")
    r.add_argument(
        "scenario",
        help="built-in scenario name (see 'scenarios') or a TOML file; with --resume, a run directory too",
    )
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
    r.add_argument(
        "--resume",
        action="store_true",
        help="continue the run from its checkpoint (a finished one too, with more --set generations=N); "
        "'run RUN_DIR --resume' takes the run's own settings and seed",
    )
    r.add_argument(
        "--quiet",
        action="store_true",
        help="only warnings and errors on stderr: no progress bar or lines, no backend, compile or stage notes "
        "(the summary on stdout stays)",
    )
    r.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    r.add_argument("--html", action="store_true", help="also write DIR/animation.html (self-contained)")
    r.add_argument(
        "--csv-layout",
        choices=CSV_LAYOUTS,
        default="toolkit",
        help="trajectory.csv's columns: by joint name with units (toolkit), or double_pendulum's "
        "time,pos1..,vel1..,tau1.. (its load_trajectory reads it)",
    )
    r.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="SECONDS",
        help="end the GA after this much search time and skip later stages (metrics.stopped)",
    )
    r.add_argument(
        "--stagnation",
        type=int,
        default=None,
        metavar="N",
        help="end the GA when its best has not improved for N generations",
    )
    r.add_argument(
        "--no-limits",
        action="store_true",
        help="run even beyond the work and memory limits (search.MAX_RK4_STEPS, MAX_MEMORY)",
    )
    r.set_defaults(func=cmd_run)

    po = sub.add_parser(
        "polish",
        help="turn a saved switching run into a feedback controller by optimal control "
        "(crocoddyl, the [oc] extra) and save it beside the run",
    )
    po.add_argument("run_dir", help="a run directory written by 'run'")
    po.add_argument("--out", default=None, help="output directory (default RUN_DIR/polished)")
    po.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a polish setting (oc.PolishSettings), e.g. --set max_iterations=100 "
        "--set 'terminal_weights=[1e2, 1e4]'; repeatable",
    )
    po.add_argument("--force", action="store_true", help="replace an existing polish.json in the output directory")
    po.add_argument(
        "--trust-cost-terms",
        action="store_true",
        help="import the run's cost_terms modules to score the polished motion (this runs their code; "
        "without it they are left out and listed in polish.json's metrics.cost_terms_skipped)",
    )
    po.add_argument("--no-figures", action="store_true", help="skip the comparison figures")
    po.add_argument(
        "--html",
        action="store_true",
        help="also write animation.html: the switching motion, then the polished one (meshcat, offline)",
    )
    po.add_argument(
        "--quiet",
        action="store_true",
        help="only warnings and errors on stderr: no stage lines (the summary on stdout stays)",
    )
    po.set_defaults(func=cmd_polish)

    sw = sub.add_parser("sweep", help="run a scenario over seeds, settings and arms on Dask (a sweep TOML)")
    sw.add_argument("sweep", help="sweep file (TOML: scenario, [set], [axes]; see the sweep module doc)")
    sw.add_argument("--out", default=None, help="sweep folder (default: sweeps/NAME); complete cells are kept")
    sw.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="a running Dask scheduler, e.g. tcp://10.0.0.1:8786 (default: an embedded local cluster)",
    )
    sw.add_argument(
        "--connect-timeout",
        type=float,
        default=10.0,
        metavar="SECONDS",
        help="how long to wait for --scheduler before giving up",
    )
    sw.add_argument("--workers", type=int, default=None, help="worker processes of the local cluster (default: cores)")
    sw.add_argument("--dry-run", action="store_true", help="list the cells and stop")
    sw.add_argument(
        "--quiet",
        action="store_true",
        help="no progress lines on stderr (sweep.log still has them; the summary and failed cells are printed)",
    )
    sw.set_defaults(func=cmd_sweep)

    b = sub.add_parser("bench", help="rollouts/s of the naive, batched and compiled paths, side by side")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--quick", action="store_true", help="a seconds-long smoke version")
    b.set_defaults(func=cmd_bench)

    w = sub.add_parser("show", help="animate a saved result in meshcat (prints the URL) or write an HTML file")
    w.add_argument("result_dir", help="a run directory written by 'run' (or its polished/ folder: both motions)")
    w.add_argument("--html", default=None, metavar="FILE", help="write a self-contained HTML animation instead")
    w.add_argument(
        "--movie",
        default=None,
        metavar="FILE.gif|FILE.mp4",
        help="write the motion as a GIF (or an MP4: ffmpeg from the imageio-ffmpeg wheel, the [movie] extra, "
        "or the PATH) instead, without a browser",
    )
    w.add_argument("--fps", type=float, default=20.0, help="frames per second of --movie")
    w.add_argument("--speed", type=float, default=1.0, help="playback speed (1 = real time)")
    w.add_argument("--hold", type=float, default=None, help="keep the viewer this many seconds (default: Ctrl-C)")
    w.set_defaults(func=cmd_show)

    rp = sub.add_parser(
        "replay", help="run a saved plan as a controller in the toolkit's simulator and in MuJoCo, side by side"
    )
    rp.add_argument(
        "run_dir", help="a run directory written by 'run', or its polished/ folder (the polished controller)"
    )
    rp.add_argument(
        "--engine",
        choices=("toolkit", "mujoco"),
        default="toolkit",
        help="mujoco: also close the loop in MuJoCo on the run's robot.urdf (the [mujoco] extra)",
    )
    rp.add_argument(
        "--dt", type=float, default=None, help="MuJoCo's step, s; must divide the scenario's dt (default: it)"
    )
    rp.add_argument("--hold", type=float, default=0.0, help="seconds after T in the LQR hold at the goal (default 0)")
    rp.add_argument(
        "--integrator", choices=("rk4", "implicit", "implicitfast"), default="rk4", help="MuJoCo's integrator"
    )
    rp.add_argument("--json", default=None, metavar="FILE", help="also write the figures as JSON")
    rp.set_defaults(func=cmd_replay)

    add_robustness(sub)
    return parser
