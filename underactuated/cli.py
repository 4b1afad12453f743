"""Command line: ``underactuated generate | info | ...`` (also ``python -m underactuated``)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from .exceptions import UnderactuatedError


def _floats(text: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number or a comma list of numbers") from None


def _joints(text: str) -> list[str | int]:
    return [int(x) if x.strip().lstrip("-").isdigit() else x.strip() for x in text.split(",") if x.strip()]


def _cmd_generate(args: argparse.Namespace) -> int:
    from .spec import ArmSpec
    from .urdf import generate_urdf

    n = args.links

    def per_link(values: list[float] | None, name: str) -> list[float] | None:
        if values is None:
            return None
        if len(values) not in (1, n):
            raise UnderactuatedError(f"--{name} takes one value or {n} (one per link), got {len(values)}")
        return values * n if len(values) == 1 else values

    if n < 2:
        raise UnderactuatedError(f"--links {n}: an arm needs at least 2 links")
    lengths = per_link(args.length, "length")
    spec = ArmSpec(
        lengths=lengths,
        masses=per_link(args.mass, "mass"),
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
    )
    xml = generate_urdf(spec)
    if args.output in (None, "-"):
        sys.stdout.write(xml)
    else:
        Path(args.output).write_text(xml)
        if args.spec_out:
            spec.save(args.spec_out)
        print(f"wrote {args.output} ({spec.n} links, passive {[f'joint{i + 1}' for i in spec.passive]})")
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    from .model import Arm

    arm = Arm.from_urdf(args.source, passive=args.passive)
    print(arm.describe())
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="underactuated",
        description="Plan and track motions of underactuated arms by switching partly stable controllers.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    g = sub.add_parser("generate", help="write the URDF of a planar n-link arm")
    g.add_argument("--links", type=int, required=True, help="number of links n >= 2")
    g.add_argument("--passive", type=_joints, required=True, help="passive joints: names (joint3) or 0-based indices, comma separated")
    g.add_argument("--length", type=_floats, default=[0.3], help="link length(s), m (one value or n)")
    g.add_argument("--mass", type=_floats, default=[0.3], help="link mass(es), kg")
    g.add_argument("--com", type=_floats, default=None, help="COM distance(s) from the joint, m (default: mid-link)")
    g.add_argument("--inertia", type=_floats, default=None, help="izz about the COM, kg m² (default: rod m l²/12)")
    g.add_argument("--damping", type=_floats, default=None, help="viscous joint damping, N m s/rad")
    g.add_argument("--friction", type=_floats, default=None, help="Coulomb joint friction, N m")
    g.add_argument("--effort", type=_floats, default=None, help="effort limit of active joints, N m")
    g.add_argument("--radius", type=_floats, default=None, help="link radius (capsule), m")
    g.add_argument("--plane", choices=["horizontal", "vertical"], default="horizontal")
    g.add_argument("--gravity", type=float, default=9.81, help="gravity magnitude, m/s²")
    g.add_argument("--name", default="arm", help="robot name")
    g.add_argument("-o", "--output", default=None, help="output URDF file (default: stdout)")
    g.add_argument("--spec-out", default=None, help="also write the spec as JSON")
    g.set_defaults(func=_cmd_generate)

    i = sub.add_parser("info", help="print an arm's joints, active/passive split, masses and PSC count")
    i.add_argument("source", help="URDF file or shipped robot name")
    i.add_argument("--passive", type=_joints, default=None, help="override the passive joints")
    i.set_defaults(func=_cmd_info)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UnderactuatedError as exc:
        print(f"underactuated {args.command}: error: {exc}", file=sys.stderr)
        return 2
