"""URDF generation (from an ``ArmSpec``) and reading (any URDF), through yourdfpy's object model.

Conventions of generated arms: joints ``joint1..jointN`` (revolute, about ``spec.axes``: z by
default), links ``link1..linkN`` along ``spec.directions`` (x by default), a massless
end-effector link ``tip`` on a fixed joint ``tip_joint``.
Passive joints carry ``effort="0"`` and no ``<transmission>``; active joints get a
``SimpleTransmission``, so any URDF consumer sees which joints are actuated.
Each link's collision shape is a capsule written as a cylinder plus two end spheres (URDF has
no capsule); their union is exactly the capsule.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yourdfpy as yd
from lxml import etree

from ..exceptions import UnderactuatedError, URDFError
from .spec import DEFAULT_AXIS, INERTIA_MAX, LENGTH_BOUNDS, MASS_BOUNDS, MAX_LINKS, ArmSpec

#: Non-zero link masses a URDF may give, kg (real robots ship 1e-9 kg virtual links).
URDF_MASS_BOUNDS = (1e-12, MASS_BOUNDS[1])
#: Largest URDF text read, bytes, and most XML elements in it (meshes are separate files: a
#: real robot's URDF is well under 1 MB and a few thousand elements).
MAX_URDF_BYTES = 16 * 2**20
MAX_URDF_ELEMENTS = 100_000
#: Most <joint> elements read (of any type, in any tree): the parsers' own limit, far above
#: what an arm may have (``spec.MAX_LINKS`` movable joints in its chain).
MAX_URDF_JOINTS = 2_000
#: Largest offset, geometry extent or mesh scale in a URDF, m: beyond it coal's distances and
#: the kinematics lose the millimetres that clearances are made of.
URDF_LENGTH_MAX = LENGTH_BOUNDS[1]

PASSIVE_RGBA = (0.85, 0.20, 0.15, 1.0)
ACTIVE_RGBA = (0.15, 0.35, 0.80, 1.0)
LINK_RGBA = (0.62, 0.64, 0.68, 1.0)
_EFFORT_INTERFACE = "hardware_interface/EffortJointInterface"


def _origin(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Homogeneous 4x4 transform from xyz and roll-pitch-yaw (URDF convention)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    T = _translation(xyz)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    return T


def _translation(xyz) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


def _z_along(direction, xyz=(0.0, 0.0, 0.0)) -> np.ndarray:
    """A frame at ``xyz`` whose z axis is the unit ``direction`` (for cylinders, which URDF lays
    along z): roll 0, pitch from z, yaw about z. Along x this is rpy (0, π/2, 0) exactly."""
    dx, dy, dz = (float(c) for c in direction)
    return _origin(xyz, (0.0, math.atan2(math.hypot(dx, dy), dz), math.atan2(dy, dx)))


def _scaled(length: float, direction) -> tuple[float, float, float]:
    """``length * direction`` as floats (+ 0.0: no -0.0 in the file)."""
    return tuple(length * float(c) + 0.0 for c in direction)  # type: ignore[return-value]


def _link(spec: ArmSpec, i: int) -> yd.Link:
    length, radius = spec.lengths[i], spec.per_link("radius")[i]
    ixx, ixy, ixz, iyy, iyz, izz = spec.inertias[i]  # type: ignore[index]
    direction, axis = spec.directions[i], spec.axes[i]
    inertial = yd.Inertial(
        origin=_translation(_scaled(spec.coms[i], direction)),
        mass=spec.masses[i],
        inertia=np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]),
    )
    along_link = _z_along(direction, _scaled(length / 2.0, direction))
    # the joint's marker cylinder lies along its axis (z: the identity, as the planar arm has it)
    along_axis = np.eye(4) if tuple(axis) == DEFAULT_AXIS else _z_along(axis)
    passive = i in spec.passive
    visuals = [
        yd.Visual(
            name=f"link{i + 1}_body",
            origin=along_link,
            geometry=yd.Geometry(cylinder=yd.Cylinder(radius=radius, length=length)),
            material=yd.Material(name="link"),
        ),
        yd.Visual(
            name=f"joint{i + 1}_{'passive' if passive else 'active'}",
            origin=along_axis,
            geometry=yd.Geometry(cylinder=yd.Cylinder(radius=2.0 * radius, length=3.0 * radius)),
            material=yd.Material(name="passive" if passive else "active"),
        ),
    ]
    collisions = [
        yd.Collision(
            name=f"link{i + 1}_capsule_body",
            origin=along_link,
            geometry=yd.Geometry(cylinder=yd.Cylinder(radius=radius, length=length)),
        ),
        yd.Collision(
            name=f"link{i + 1}_capsule_cap0",
            origin=np.eye(4),
            geometry=yd.Geometry(sphere=yd.Sphere(radius=radius)),
        ),
        yd.Collision(
            name=f"link{i + 1}_capsule_cap1",
            origin=_translation(_scaled(length, direction)),
            geometry=yd.Geometry(sphere=yd.Sphere(radius=radius)),
        ),
    ]
    return yd.Link(name=f"link{i + 1}", inertial=inertial, visuals=visuals, collisions=collisions)


def build_robot(spec: ArmSpec) -> yd.Robot:
    """The yourdfpy object model of the arm described by ``spec``."""
    links = [yd.Link(name="base_link")]
    joints = []
    # Vertical plane: turn the base's xy plane into the world xz plane so that URDF gravity
    # (−z in the world) acts along the base's −y axis. Horizontal: the base is the world frame
    # (gravity normal to the plane of the default z-axis arm).
    base_rpy = (math.pi / 2.0, 0.0, 0.0) if spec.plane == "vertical" else (0.0, 0.0, 0.0)
    for i in range(spec.n):
        links.append(_link(spec, i))
        passive = i in spec.passive
        joints.append(
            yd.Joint(
                name=f"joint{i + 1}",
                type="revolute",
                parent="base_link" if i == 0 else f"link{i}",
                child=f"link{i + 1}",
                origin=(
                    _origin(rpy=base_rpy)
                    if i == 0
                    else _translation(_scaled(spec.lengths[i - 1], spec.directions[i - 1]))
                ),
                axis=np.array(spec.axes[i], dtype=float),
                dynamics=yd.Dynamics(damping=spec.damping[i], friction=spec.friction[i]),  # type: ignore[index]
                limit=yd.Limit(
                    effort=0.0 if passive else spec.effort[i],  # type: ignore[index]
                    velocity=spec.velocity[i],  # type: ignore[index]
                    lower=spec.lower[i],  # type: ignore[index]
                    upper=spec.upper[i],  # type: ignore[index]
                ),
            )
        )
    links.append(yd.Link(name="tip"))
    joints.append(
        yd.Joint(
            name="tip_joint",
            type="fixed",
            parent=f"link{spec.n}",
            child="tip",
            origin=_translation(_scaled(spec.lengths[-1], spec.directions[-1])),
        )
    )
    transmissions = [
        yd.Transmission(
            name=f"joint{i + 1}_transmission",
            type="transmission_interface/SimpleTransmission",
            joints=[yd.TransmissionJoint(name=f"joint{i + 1}", hardware_interfaces=[_EFFORT_INTERFACE])],
            actuators=[
                yd.Actuator(
                    name=f"joint{i + 1}_motor",
                    mechanical_reduction=1.0,
                    hardware_interfaces=[_EFFORT_INTERFACE],
                )
            ],
        )
        for i in spec.active
    ]
    materials = [
        yd.Material(name="link", color=yd.Color(rgba=np.array(LINK_RGBA))),
        yd.Material(name="active", color=yd.Color(rgba=np.array(ACTIVE_RGBA))),
        yd.Material(name="passive", color=yd.Color(rgba=np.array(PASSIVE_RGBA))),
    ]
    return yd.Robot(
        name=spec.name,
        links=links,
        joints=joints,
        materials=materials,
        transmission=transmissions,
    )


def generate_urdf(spec: ArmSpec, path: str | Path | None = None) -> str:
    """Write the arm's URDF; return it as a string (and save it to ``path`` if given).

    The result is validated by loading it back with yourdfpy (Pinocchio loads it in ``Arm``).
    """
    robot = build_robot(spec)
    urdf = yd.URDF(robot=robot, build_scene_graph=False, load_meshes=False)
    root = urdf._write_robot(robot)
    # yourdfpy models <transmission> but does not write it with the robot (and its writer
    # drops <type> and <mechanicalReduction>): append it here, following the ROS schema.
    for transmission in robot.transmission:
        _write_transmission(root, transmission)
    etree.indent(root, space="  ")
    xml = etree.tostring(root, xml_declaration=True, encoding="utf-8").decode() + "\n"
    parsed = parse_urdf(xml)
    if [j.name for j in parsed.joints] != [f"joint{i + 1}" for i in range(spec.n)]:
        raise URDFError("generated URDF did not round-trip through yourdfpy")  # pragma: no cover
    if path is not None:
        Path(path).write_text(xml)
    return xml


def _write_transmission(root: etree._Element, transmission: yd.Transmission) -> None:
    element = etree.SubElement(root, "transmission", name=transmission.name)
    etree.SubElement(element, "type").text = transmission.type
    for joint in transmission.joints:
        j = etree.SubElement(element, "joint", name=joint.name)
        for interface in joint.hardware_interfaces:
            etree.SubElement(j, "hardwareInterface").text = interface
    for actuator in transmission.actuators:
        a = etree.SubElement(element, "actuator", name=actuator.name)
        for interface in actuator.hardware_interfaces:
            etree.SubElement(a, "hardwareInterface").text = interface
        if actuator.mechanical_reduction is not None:
            etree.SubElement(a, "mechanicalReduction").text = str(actuator.mechanical_reduction)


@dataclass(frozen=True)
class ParsedURDF:
    """What the toolkit needs from a URDF before Pinocchio sees it.

    Attributes:
        xml: the URDF text.
        base_dir: folder of the file (for relative mesh paths), or None for a string.
        robot: yourdfpy's object model.
        joints: the movable joints in chain order (root to tip).
        detected_passive: names of joints that the URDF marks unactuated (``effort="0"``, or no
            ``<transmission>`` where other joints have one).
    """

    xml: str
    base_dir: Path | None
    robot: yd.Robot
    joints: tuple[yd.Joint, ...]
    detected_passive: tuple[str, ...]
    path: Path | None = None


def parse_urdf(source: str | Path) -> ParsedURDF:
    """Parse a URDF given as a file path or an XML string; check it is a serial revolute chain.

    The XML is parsed strictly (no recovery) and checked before yourdfpy and Pinocchio see it:
    required names and attributes, finite numbers, non-negative masses, non-zero axes, one tree.
    (Pinocchio's URDF reader silently drops a link's inertial or geometry it cannot read.)

    Raises:
        URDFError: the file is missing, does not parse, or is not a serial chain of revolute
            joints.
    """
    base_dir: Path | None = None
    if isinstance(source, bytes):
        raise URDFError("pass a URDF as a path or as XML text (str), not bytes")
    text = str(source).lstrip("\ufeff")
    if isinstance(source, Path) or not text.lstrip().startswith("<"):
        path = Path(source)
        if not is_file(path):
            raise URDFError(f"URDF file {short_repr(str(source))} does not exist (expected a path or XML text)")
        try:
            size = path.stat().st_size
        except OSError as exc:
            raise URDFError(f"cannot read URDF file {str(path)!r}: {exc}") from None
        if size > MAX_URDF_BYTES:
            raise URDFError(
                f"URDF file {str(path)!r} has {size} bytes; at most {MAX_URDF_BYTES} are read "
                "(urdf.MAX_URDF_BYTES: a URDF keeps its meshes in separate files)"
            )
        try:
            text = path.read_bytes().decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise URDFError(f"URDF file {str(path)!r} is not UTF-8 text: {exc}") from None
        except OSError as exc:
            raise URDFError(f"cannot read URDF file {str(path)!r}: {exc}") from None
        base_dir = path.resolve().parent
    text = text.lstrip()  # whitespace before an XML declaration is an error to libxml2, harmless here
    if len(text) > MAX_URDF_BYTES:
        raise URDFError(
            f"URDF text has {len(text)} characters; at most {MAX_URDF_BYTES} are read "
            "(urdf.MAX_URDF_BYTES: a URDF keeps its meshes in separate files)"
        )
    try:
        parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=True)
        root = etree.fromstring(text.encode(), parser=parser)
    except etree.XMLSyntaxError as exc:
        raise URDFError(f"URDF is not well-formed XML: {exc}") from None
    if root is None:  # pragma: no cover - lxml raises instead for strict parsers
        raise URDFError("URDF is empty")
    _check_xml(root)
    try:
        urdf = yd.URDF.load(
            io.BytesIO(text.encode()),
            build_scene_graph=False,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # lxml and yourdfpy raise many types; none must escape unexplained
        raise URDFError(f"URDF does not parse: {type(exc).__name__}: {exc}") from exc
    robot = urdf.robot
    # yourdfpy models <transmission> but does not read it with the robot: read the joint names.
    tx_joints = {j.get("name") for t in root.iter("transmission") for j in t.iter("joint")}
    movable = [j for j in robot.joints if j.type != "fixed"]
    bad = [f"{j.name} ({j.type})" for j in movable if j.type != "revolute"]
    if bad:
        raise URDFError(
            f"only revolute joints are supported (continuous, prismatic, floating ... are not); found {', '.join(bad)}"
        )
    if not movable:
        raise URDFError("URDF has no revolute joint")
    mimic = [f"{j.name} (mimics {j.mimic.joint})" for j in movable if j.mimic is not None]
    if mimic:
        raise URDFError(f"mimic joints are not independent degrees of freedom: {', '.join(mimic)}")
    if len(movable) > MAX_LINKS:  # before the chain is walked and before Pinocchio's data (n³)
        raise URDFError(
            f"URDF has {len(movable)} revolute joints; an arm may have at most {MAX_LINKS} "
            "(spec.MAX_LINKS; Pinocchio's data grows as n³: about 70 MB at 100 joints, 4 GB at 400)"
        )
    chain = _serial_order(robot, movable)
    has_tx = bool(tx_joints)
    passive = tuple(
        j.name for j in chain if (j.limit is not None and j.limit.effort == 0.0) or (has_tx and j.name not in tx_joints)
    )
    return ParsedURDF(
        text, base_dir, robot, tuple(chain), passive, None if base_dir is None else base_dir / Path(str(source)).name
    )


def spec_beside(parsed: ParsedURDF) -> ArmSpec | None:
    """The spec a URDF file was generated from: ``NAME.json`` beside ``NAME.urdf`` that
    regenerates exactly this text (the shipped robots, ``underactuated generate --spec-out``),
    else None. A URDF holds no gravity; such a spec says what the arm was declared with."""
    if parsed.path is None:
        return None
    candidate = parsed.path.with_suffix(".json")
    if not is_file(candidate):
        return None
    try:
        spec = ArmSpec.load(candidate)
        same = generate_urdf(spec) == parsed.xml
    except (UnderactuatedError, OSError, ValueError, TypeError, KeyError):
        return None  # another kind of JSON file: not a declaration
    return spec if same else None


def short_repr(text: str, limit: int = 120) -> str:
    """``repr(text)``, cut to about ``limit`` characters for error messages."""
    return repr(text) if len(text) <= limit else repr(text[:limit]) + f"... ({len(text)} characters)"


def is_file(path: Path) -> bool:
    """``path.is_file()`` that is False (not an OSError) for names no file can have."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
_SHAPES = {"box": (("size", 3),), "cylinder": (("radius", 1), ("length", 1)), "sphere": (("radius", 1),)}


def _numbers(
    element: etree._Element,
    attr: str,
    count: int,
    where: str,
    required: bool = False,
    minimum: float | None = None,
    bound: float | None = None,
) -> np.ndarray | None:
    """The ``count`` finite numbers of ``element``'s attribute ``attr`` (None if absent)."""
    raw = element.get(attr)
    if raw is None:
        if required:
            raise URDFError(f"{where}: <{element.tag}> needs a {attr!r} attribute")
        return None
    try:
        values = np.array([float(x) for x in raw.split()])
    except ValueError:
        raise URDFError(f"{where}: <{element.tag} {attr}={raw!r}> is not a number") from None
    if values.size != count:
        raise URDFError(f"{where}: <{element.tag} {attr}={raw!r}> must have {count} number(s)")
    if not np.all(np.isfinite(values)):
        raise URDFError(f"{where}: <{element.tag} {attr}={raw!r}> must be finite")
    if minimum is not None and np.any(values < minimum):
        raise URDFError(f"{where}: <{element.tag} {attr}={raw!r}> must be >= {minimum:g}")
    if bound is not None and np.any(np.abs(values) > bound):
        raise URDFError(
            f"{where}: <{element.tag} {attr}={raw!r}> must be within ±{bound:g} "
            "(larger values leave distances and dynamics without meaningful digits)"
        )
    return values


def _check_origin(parent: etree._Element, where: str) -> None:
    origin = parent.find("origin")
    if origin is not None:
        _numbers(origin, "xyz", 3, where, bound=URDF_LENGTH_MAX)
        _numbers(origin, "rpy", 3, where)


def _check_geometry(element: etree._Element, where: str) -> None:
    _check_origin(element, where)
    geometry = element.find("geometry")
    shapes = [] if geometry is None else [c for c in geometry if isinstance(c.tag, str)]
    if len(shapes) != 1:
        raise URDFError(f"{where}: <geometry> must hold exactly one shape, found {[c.tag for c in shapes]}")
    shape = shapes[0]
    if shape.tag == "mesh":
        if not (shape.get("filename") or "").strip():
            raise URDFError(f"{where}: <mesh> needs a 'filename' attribute")
        _numbers(shape, "scale", 3, where, bound=URDF_LENGTH_MAX)
    elif shape.tag in _SHAPES:
        for attr, count in _SHAPES[shape.tag]:
            _numbers(shape, attr, count, where, required=True, minimum=0.0, bound=URDF_LENGTH_MAX)
    else:
        raise URDFError(f"{where}: unsupported shape <{shape.tag}> (URDF has box, cylinder, sphere, mesh)")
    material = element.find("material")
    color = None if material is None else material.find("color")
    if color is not None:
        _numbers(color, "rgba", 4, where)


def _unique_name(element: etree._Element, seen: list[str]) -> str:
    """The element's ``name``, appended to ``seen``; URDFError if missing or used twice."""
    name = element.get("name")
    if not name:
        raise URDFError(f"a <{element.tag}> has no 'name' attribute (after {element.tag}s {seen})")
    if name in seen:
        raise URDFError(f"{element.tag} name {name!r} is used twice")
    seen.append(name)
    return name


def _check_xml(root: etree._Element) -> None:
    """Names, references, numbers and tree structure of a URDF document; URDFError if wrong."""
    if root.tag != "robot":
        raise URDFError(f"the root element is <{root.tag}>; a URDF's root element is <robot>")
    if not root.get("name"):
        raise URDFError("<robot> needs a 'name' attribute")
    elements = sum(1 for _ in root.iter())
    if elements > MAX_URDF_ELEMENTS:
        raise URDFError(
            f"URDF has {elements} XML elements; at most {MAX_URDF_ELEMENTS} are read (urdf.MAX_URDF_ELEMENTS)"
        )
    n_joints = len(root.findall("joint"))
    if n_joints > MAX_URDF_JOINTS:
        raise URDFError(
            f"URDF has {n_joints} <joint> elements; at most {MAX_URDF_JOINTS} are read (urdf.MAX_URDF_JOINTS)"
        )
    links: list[str] = []
    for link in root.findall("link"):
        name = _unique_name(link, links)
        where = f"link {name!r}"
        inertial = link.find("inertial")
        if inertial is not None:
            _check_origin(inertial, where)
            mass = inertial.find("mass")
            if mass is None:
                raise URDFError(f"{where}: <inertial> needs a <mass>")
            m = float(_numbers(mass, "value", 1, where, required=True, minimum=0.0)[0])  # type: ignore[index]
            if m != 0.0 and not URDF_MASS_BOUNDS[0] <= m <= URDF_MASS_BOUNDS[1]:
                raise URDFError(
                    f"{where}: <mass value={m:g}> kg is outside {URDF_MASS_BOUNDS[0]:g}.."
                    f"{URDF_MASS_BOUNDS[1]:g} kg (or 0, massless): Pinocchio drops the centre of mass "
                    "of lighter links"
                )
            inertia = inertial.find("inertia")
            if inertia is None:
                raise URDFError(f"{where}: <inertial> needs an <inertia>")
            for attr in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                _numbers(inertia, attr, 1, where, required=True, bound=INERTIA_MAX)
        for kind in ("visual", "collision"):
            for element in link.findall(kind):
                _check_geometry(element, f"{where} <{kind}>")
    joints: list[str] = []
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    for joint in root.findall("joint"):
        name = _unique_name(joint, joints)
        where = f"joint {name!r}"
        kind = joint.get("type")
        if kind not in _JOINT_TYPES:
            raise URDFError(f"{where}: type {kind!r}; URDF joint types are {', '.join(_JOINT_TYPES)}")
        ends = {}
        for end in ("parent", "child"):
            element = joint.find(end)
            link = None if element is None else element.get("link")
            if not link:
                raise URDFError(f"{where}: needs <{end} link=...>")
            if link not in links:
                raise URDFError(f"{where}: {end} link {link!r} is not a <link> of this URDF")
            ends[end] = link
        if ends["child"] in parent_of:
            raise URDFError(
                f"not a tree: link {ends['child']!r} is the child of both joint "
                f"{parent_of[ends['child']]!r} and joint {name!r}"
            )
        parent_of[ends["child"]] = name
        children.setdefault(ends["parent"], []).append(ends["child"])
        _check_origin(joint, where)
        axis = joint.find("axis")
        if axis is not None:
            xyz = _numbers(axis, "xyz", 3, where)
            if xyz is not None and kind != "fixed" and np.linalg.norm(xyz) < 1e-12:  # fixed: unused
                raise URDFError(f"{where}: <axis xyz={axis.get('xyz')!r}> is the zero vector")
        limit = joint.find("limit")
        if limit is None and kind in ("revolute", "prismatic"):
            raise URDFError(f"{where}: a {kind} joint needs a <limit effort=... velocity=...>")
        if limit is not None:
            _numbers(limit, "effort", 1, where, required=kind in ("revolute", "prismatic"), minimum=0.0)
            _numbers(limit, "velocity", 1, where, required=kind in ("revolute", "prismatic"), minimum=0.0)
            _numbers(limit, "lower", 1, where)
            _numbers(limit, "upper", 1, where)
        dynamics = joint.find("dynamics")
        if dynamics is not None:
            _numbers(dynamics, "damping", 1, where, minimum=0.0)
            _numbers(dynamics, "friction", 1, where, minimum=0.0)
    if not links:
        raise URDFError("URDF has no <link>")
    roots = [link for link in links if link not in parent_of]
    if len(roots) != 1:
        raise URDFError(f"URDF must have one root link, found {roots or 'none (the joints form a loop)'}")
    seen, stack = {roots[0]}, [roots[0]]
    while stack:
        for child in children.get(stack.pop(), []):
            seen.add(child)
            stack.append(child)
    unreached = [link for link in links if link not in seen]
    if unreached:
        raise URDFError(f"not a tree: links {unreached} form a loop not connected to the root {roots[0]!r}")


def _serial_order(robot: yd.Robot, movable: list[yd.Joint]) -> list[yd.Joint]:
    """Movable joints ordered root to tip; error if they branch."""
    children: dict[str, list[yd.Joint]] = {}
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j)
    child_links = {j.child for j in robot.joints}
    roots = [link.name for link in robot.links if link.name not in child_links]
    if len(roots) != 1:
        raise URDFError(f"URDF must have one root link, found {roots}")
    order: list[yd.Joint] = []
    stack = [roots[0]]
    while stack:
        link = stack.pop()
        kids = children.get(link, [])
        moving_below = [j for j in kids if _has_movable_below(j, children)]
        if len(moving_below) > 1:
            raise URDFError(
                f"not a serial chain: link {link!r} has several moving branches "
                f"({', '.join(j.name for j in moving_below)})"
            )
        for j in kids:
            if j.type != "fixed":
                order.append(j)
            stack.append(j.child)
    if len(order) != len(movable):  # pragma: no cover - defensive
        raise URDFError("URDF joints do not form one tree")
    return order


def _has_movable_below(joint: yd.Joint, children: dict[str, list[yd.Joint]]) -> bool:
    if joint.type != "fixed":
        return True
    return any(_has_movable_below(j, children) for j in children.get(joint.child, []))
