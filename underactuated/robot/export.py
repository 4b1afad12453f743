"""Writing the URDF of a Pinocchio model (``Arm.from_pinocchio``), checked by building it back.

``model_urdf`` writes a serial revolute chain: its kinematic tree, the inertia of each joint
(``model.inertias``: all the bodies appended to it) on the joint's link, position, velocity and
effort limits, viscous damping and Coulomb friction, the passive split (a ``<transmission>`` on
each active joint only, as ``generate_urdf`` writes it), the frames, and the collision and
visual geometry. The text is returned only once Pinocchio builds from it the same model: equal
limits, damping and friction (numbers are written as Python's shortest exact repr, so they read
back bit for bit), M(q) by CRBA and h(q, v) by RNEA equal at ``CHECK_STATES`` random states to
``CHECK_TOLERANCE``, the tip frame where it was, and the same shapes on the same joints.

Frames: each joint's link is named after the body frame on it (else ``JOINTNAME_link``); a
fixed-joint frame with its body becomes that fixed joint and link, and any other frame a
massless link on a fixed joint, so frame names survive. When the tip frame would not be the one
a URDF reader takes (``default_tip``), a frame ``tip`` is added at its place.

Geometry: coal spheres, cylinders and boxes as themselves; a capsule as a cylinder and two end
spheres of its radius (URDF has no capsule: the toolkit's convention, which ``Scene`` measures
as one exact capsule); a mesh by the absolute path of its file (``meshPath``) and its scale.

What a URDF cannot hold raises ``URDFError`` naming it: other coal shapes (cone, ellipsoid,
convex, plane, half-space, height field, octree), a mesh without a file, non-zero armature,
non-finite numbers, and what the toolkit's own reader refuses (``parse_urdf``). Gravity is not
part of a URDF: the arm keeps it, and run directories record it (``result.json``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from lxml import etree

from ..exceptions import URDFError
from .urdf import is_file, parse_urdf

#: Largest difference of M(q) and of h(q, v) between a model and the one built from its URDF,
#: relative to their largest entry (every number reads back exactly; only rotations, written as
#: roll-pitch-yaw angles, round, by ~1e-16).
CHECK_TOLERANCE = 1e-10
#: Random states (q uniform in [−π, π] rad, v standard normal in rad/s) the check compares at.
CHECK_STATES = 5

_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}
_EFFORT_INTERFACE = "hardware_interface/EffortJointInterface"
_SHAPES_HELD = (
    "URDF holds spheres, cylinders, boxes and meshes read from a file (and capsules, written as a cylinder and "
    "two spheres)"
)


def default_tip(frames: Sequence[str]) -> str:
    """The tip frame an arm takes when none is named: ``tip`` if there is one, else the last frame."""
    return "tip" if "tip" in frames else frames[-1]


def model_urdf(
    model: pin.Model,
    collision_model: pin.GeometryModel,
    visual_model: pin.GeometryModel,
    *,
    name: str,
    passive: Sequence[str],
    tip: str,
) -> str:
    """The URDF text of a serial revolute chain (module doc), checked by building it back.

    Args:
        model: the Pinocchio model (nq = nv = n revolute joints, each the child of the one before).
        collision_model, visual_model: its geometry.
        name: the robot name written into the URDF.
        passive: names of the passive joints (no ``<transmission>``).
        tip: the end-effector frame of the arm.

    Raises:
        URDFError: something the URDF cannot hold, named (or, for a model this module cannot
            write, what differs in the model built back).
    """
    _check_writable(model)
    try:
        xml = _write(model, collision_model, visual_model, name, passive, tip, tip_link=False)
    except ValueError as exc:  # lxml: a name XML cannot hold (control characters, NUL)
        raise URDFError(f"a name of the model cannot be written into XML: {exc}") from None
    if _same_tip(model, _check(xml, model, collision_model, visual_model), tip):
        return xml
    if "tip" in (f.name for f in model.frames):
        raise URDFError(
            f"the tip frame {tip!r} would not be the arm's tip when it is loaded from its URDF: a URDF "
            "reader takes the frame 'tip', which this model has elsewhere; pass tip='tip' or rename that frame"
        )
    xml = _write(model, collision_model, visual_model, name, passive, tip, tip_link=True)
    if not _same_tip(model, _check(xml, model, collision_model, visual_model), tip):  # pragma: no cover
        raise URDFError(f"the URDF written from the model loses its tip frame {tip!r}")
    return xml


# ---------------------------------------------------------------------------------- writing
def _num(x: float) -> str:
    return repr(float(x) + 0.0)  # the shortest text that reads back exactly; + 0.0: no -0.0


def _nums(values: Any) -> str:
    return " ".join(_num(x) for x in np.asarray(values, dtype=float).ravel())


def _origin(parent: etree._Element, placement: pin.SE3) -> None:
    rpy = pin.rpy.matrixToRpy(placement.rotation)
    etree.SubElement(parent, "origin", xyz=_nums(placement.translation), rpy=_nums(rpy))


def _joint_label(model: pin.Model, j: int) -> str:
    return "the universe" if j == 0 else f"joint {model.names[j]!r}"


def _check_writable(model: pin.Model) -> None:
    """URDFError for what no URDF holds: armature and non-finite numbers."""
    armature = np.asarray(model.armature, dtype=float)
    if np.any(armature != 0):
        raise URDFError(
            f"armature {armature.tolist()} kg m² (rotor inertia added to M): URDF has no field for it; "
            "set model.armature to zero, or add it to the link inertias"
        )
    for key, unit in (
        ("lowerPositionLimit", "rad"),
        ("upperPositionLimit", "rad"),
        ("velocityLimit", "rad/s"),
        ("effortLimit", "N m"),
        ("damping", "N m s/rad"),
        ("friction", "N m"),
    ):
        values = np.asarray(getattr(model, key), dtype=float)
        bad = [model.names[i + 1] for i in range(values.size) if not np.isfinite(values[i])]
        if bad:
            raise URDFError(
                f"{key} {values.tolist()} {unit} is not finite at joint(s) {bad}: a URDF holds finite numbers "
                "(Pinocchio's default limits, ±1.8e308, are finite)"
            )
    for j in range(1, model.njoints):
        M, Y = model.jointPlacements[j], model.inertias[j]
        if not (np.all(np.isfinite(M.homogeneous)) and np.all(np.isfinite(Y.toDynamicParameters()))):
            raise URDFError(f"{_joint_label(model, j)}: its placement or inertia is not finite")


def _pieces(obj: pin.GeometryObject, kind: str, model: pin.Model) -> list[tuple[str, dict[str, Any], pin.SE3]]:
    """The URDF shapes of a geometry object: (tag, attributes, placement in its joint's frame)."""
    g, M = obj.geometry, obj.placement
    if isinstance(g, coal.Sphere):
        return [("sphere", {"radius": g.radius}, M)]
    if isinstance(g, coal.Cylinder):
        return [("cylinder", {"radius": g.radius, "length": 2.0 * g.halfLength}, M)]
    if isinstance(g, coal.Box):
        return [("box", {"size": tuple(2.0 * np.asarray(g.halfSide, dtype=float))}, M)]
    if isinstance(g, coal.Capsule):  # along z, like a cylinder: the toolkit's cylinder and two end spheres
        r, h = g.radius, g.halfLength
        ends = [M * pin.SE3(np.eye(3), np.array([0.0, 0.0, s * h])) for s in (-1.0, 1.0)]
        return [("cylinder", {"radius": r, "length": 2.0 * h}, M), *(("sphere", {"radius": r}, e) for e in ends)]
    where = f"{kind} geometry {obj.name!r} (on {_joint_label(model, obj.parentJoint)})"
    if isinstance(g, coal.BVHModelBase):
        path = str(obj.meshPath or "")
        if not path or not is_file(Path(path)):
            raise URDFError(
                f"{where} is a coal {type(g).__name__} mesh without a file (meshPath {path!r}): a URDF names "
                "its meshes by file; load the mesh from a file or remove the object from the geometry model"
            )
        return [("mesh", {"filename": str(Path(path).resolve()), "scale": tuple(obj.meshScale)}, M)]
    raise URDFError(
        f"{where} is a coal {type(g).__name__}: {_SHAPES_HELD}; replace it by one of those or remove it "
        "from the geometry model"
    )


def _write_piece(
    link: etree._Element, kind: str, name: str, piece: tuple[str, dict[str, Any], pin.SE3], rgba: Any
) -> None:
    tag, attrs, placement = piece
    element = etree.SubElement(link, kind, name=name)
    _origin(element, placement)
    geometry = etree.SubElement(element, "geometry")
    etree.SubElement(geometry, tag, {k: v if isinstance(v, str) else _nums(v) for k, v in attrs.items()})
    if rgba is not None:
        material = etree.SubElement(element, "material", name=f"{name}_color")
        etree.SubElement(material, "color", rgba=_nums(rgba))


def _write(
    model: pin.Model,
    collision_model: pin.GeometryModel,
    visual_model: pin.GeometryModel,
    name: str,
    passive: Sequence[str],
    tip: str,
    tip_link: bool,
) -> str:
    frames = list(model.frames)
    body, joint_kind = pin.FrameType.BODY, pin.FrameType.JOINT
    joint_frame: dict[int, int] = {}  # movable joint -> its JOINT frame
    for k, f in enumerate(frames):
        if f.type == joint_kind and f.parentJoint > 0 and f.name == model.names[f.parentJoint]:
            joint_frame.setdefault(f.parentJoint, k)
    on_joint: dict[int, int] = {}  # joint (0: the universe) -> the body frame that is its link
    for k, f in enumerate(frames):
        j = f.parentJoint
        at_joint = f.parentFrame == 0 if j == 0 else f.parentFrame == joint_frame.get(j)
        if f.type == body and j not in on_joint and at_joint and np.array_equal(f.placement.homogeneous, np.eye(4)):
            on_joint[j] = k
    taken = {f.name for f in frames} | set(model.names)
    links: dict[str, tuple[etree._Element, pin.SE3]] = {}  # name -> element, placement in its joint's frame
    fixed: set[str] = set(model.names[1:])
    root = etree.Element("robot", name=name)

    def fresh(base: str, used: Any, invented: bool) -> str:
        """``base``, or ``base_2``, ``base_3``, ... if it is used (an invented name avoids every frame's)."""
        out, k = base, 2
        while out in used or ((invented or out != base) and out in taken):
            out, k = f"{base}_{k}", k + 1
        return out

    def add_link(link_name: str, placement: pin.SE3, invented: bool = False) -> str:
        link_name = fresh(link_name, links, invented)
        links[link_name] = (etree.SubElement(root, "link", name=link_name), placement)
        return link_name

    def add_fixed(joint_name: str, parent: str, child: str, invented: bool = False) -> None:
        joint_name = fresh(joint_name, fixed, invented)
        fixed.add(joint_name)
        element = etree.SubElement(root, "joint", name=joint_name, type="fixed")
        _origin(element, links[parent][1].inverse() * links[child][1])
        etree.SubElement(element, "parent", link=parent)
        etree.SubElement(element, "child", link=child)

    main = {}
    for j in range(model.njoints):
        if j in on_joint:
            main[j] = add_link(frames[on_joint[j]].name, pin.SE3.Identity())
        else:
            main[j] = add_link("base_link" if j == 0 else f"{model.names[j]}_link", pin.SE3.Identity(), invented=True)
    link_of: dict[int, str] = {0: main[0]}
    paired: set[int] = set()
    for k, f in enumerate(frames):
        j = f.parentJoint
        if k == 0 or k in paired or on_joint.get(j) == k or joint_frame.get(j) == k:
            link_of.setdefault(k, main[j])
            continue
        p = f.parentFrame
        parent = link_of[p] if p in link_of and frames[p].parentJoint == j else main[j]
        if f.type == pin.FrameType.FIXED_JOINT:
            child = next(
                (
                    b
                    for b in range(k + 1, len(frames))
                    if frames[b].type == body
                    and frames[b].parentFrame == k
                    and frames[b].parentJoint == j
                    and b not in on_joint.values()
                    and np.array_equal(frames[b].placement.homogeneous, f.placement.homogeneous)
                ),
                None,
            )
            if child is not None:
                paired.add(child)
            if child is not None:
                link = add_link(frames[child].name, f.placement)
            else:
                link = add_link(f"{f.name}_link", f.placement, invented=True)
            add_fixed(f.name, parent, link)
            link_of[k] = link
            if child is not None:
                link_of[child] = link
        else:
            link_of[k] = add_link(f.name, f.placement)
            add_fixed(f"{f.name}_joint", parent, link_of[k], invented=True)
    if tip_link:
        t = frames[model.getFrameId(tip)]
        add_fixed("tip_joint", main[t.parentJoint], add_link("tip", t.placement), invented=True)
    for j in range(1, model.njoints):
        Y = model.inertias[j]
        if Y.mass == 0 and not np.any(Y.inertia):
            continue
        inertial = etree.SubElement(links[main[j]][0], "inertial")
        etree.SubElement(inertial, "origin", xyz=_nums(Y.lever), rpy="0.0 0.0 0.0")
        etree.SubElement(inertial, "mass", value=_num(Y.mass))
        I = np.asarray(Y.inertia, dtype=float)  # noqa: E741 - the inertia tensor about the COM
        keys = {"ixx": I[0, 0], "ixy": I[0, 1], "ixz": I[0, 2], "iyy": I[1, 1], "iyz": I[1, 2], "izz": I[2, 2]}
        etree.SubElement(inertial, "inertia", {k: _num(v) for k, v in keys.items()})
    for kind, geometry in (("visual", visual_model), ("collision", collision_model)):
        for obj in geometry.geometryObjects:
            pieces = _pieces(obj, kind, model)
            rgba = obj.meshColor if kind == "visual" and obj.overrideMaterial else None
            suffixes = ["_capsule_body", "_capsule_cap0", "_capsule_cap1"] if len(pieces) == 3 else [""]
            for piece, suffix in zip(pieces, suffixes):
                _write_piece(links[main[obj.parentJoint]][0], kind, f"{obj.name}{suffix}", piece, rgba)
    for j in range(1, model.njoints):
        parent = main[model.parents[j]]
        frame = joint_frame.get(j)
        if frame is not None and frames[frame].parentFrame in link_of:
            p = frames[frame].parentFrame
            parent = link_of[p] if frames[p].parentJoint == model.parents[j] else parent
        element = etree.SubElement(root, "joint", name=model.names[j], type="revolute")
        _origin(element, links[parent][1].inverse() * model.jointPlacements[j])
        etree.SubElement(element, "parent", link=parent)
        etree.SubElement(element, "child", link=main[j])
        joint = model.joints[j]
        axis = _AXES.get(joint.shortname())
        etree.SubElement(element, "axis", xyz=_nums(axis if axis is not None else joint.extract().axis))
        i = model.idx_vs[j]
        etree.SubElement(
            element,
            "limit",
            effort=_num(model.effortLimit[i]),
            velocity=_num(model.velocityLimit[i]),
            lower=_num(model.lowerPositionLimit[model.idx_qs[j]]),
            upper=_num(model.upperPositionLimit[model.idx_qs[j]]),
        )
        etree.SubElement(element, "dynamics", damping=_num(model.damping[i]), friction=_num(model.friction[i]))
    for j in range(1, model.njoints):
        joint_name = model.names[j]
        if joint_name in passive:
            continue
        transmission = etree.SubElement(root, "transmission", name=f"{joint_name}_transmission")
        etree.SubElement(transmission, "type").text = "transmission_interface/SimpleTransmission"
        etree.SubElement(
            etree.SubElement(transmission, "joint", name=joint_name), "hardwareInterface"
        ).text = _EFFORT_INTERFACE
        actuator = etree.SubElement(transmission, "actuator", name=f"{joint_name}_motor")
        etree.SubElement(actuator, "hardwareInterface").text = _EFFORT_INTERFACE
        etree.SubElement(actuator, "mechanicalReduction").text = "1.0"
    etree.indent(root, space="  ")
    return etree.tostring(root, xml_declaration=True, encoding="utf-8").decode() + "\n"


# ---------------------------------------------------------------------------------- checking
def _close(a: np.ndarray, b: np.ndarray, what: str) -> None:
    scale = max(float(np.abs(a).max(initial=0.0)), float(np.abs(b).max(initial=0.0)), 1e-300)
    err = float(np.abs(a - b).max(initial=0.0))
    if err > CHECK_TOLERANCE * scale:
        raise URDFError(
            f"the URDF written from the model does not build it back: {what} differs by {err:.3g} "
            f"(largest entry {scale:.3g}; tolerance {CHECK_TOLERANCE:g} of it)"
        )


def _same_pieces(model: pin.Model, original: pin.GeometryModel, built: pin.GeometryModel, kind: str) -> None:
    """URDFError unless ``built`` holds the shapes of ``original`` (capsules as three) on the same joints."""
    have: dict[int, list[Any]] = {}  # joint -> the shapes built on it, each matched once
    for o in built.geometryObjects:
        have.setdefault(o.parentJoint, []).extend(_pieces(o, kind, model))

    def same(a: Any, b: Any) -> bool:
        (ta, aa, Ma), (tb, ab, Mb) = a, b
        if ta != tb or aa.keys() != ab.keys():
            return False
        for key in aa:
            if isinstance(aa[key], str):
                if aa[key] != ab[key]:
                    return False
            elif not np.allclose(aa[key], ab[key], rtol=1e-12, atol=0.0):
                return False
        length = 1e-12 * max(1.0, float(np.abs(Ma.translation).max()))
        moved = np.abs(Ma.translation - Mb.translation).max() <= length
        return bool(moved and (ta == "sphere" or np.abs(Ma.rotation - Mb.rotation).max() <= 1e-12))

    for o in original.geometryObjects:
        for piece in _pieces(o, kind, model):
            left = have.get(o.parentJoint, [])
            match = next((i for i, other in enumerate(left) if same(piece, other)), None)
            if match is None:
                raise URDFError(
                    f"the URDF written from the model does not build its {kind} geometry back: no {piece[0]} "
                    f"{piece[1]} on {_joint_label(model, o.parentJoint)} in the model built from it"
                )
            left.pop(match)
    extra = sum(len(left) for left in have.values())
    if extra:
        raise URDFError(f"the URDF written from the model builds {extra} {kind} shape(s) it did not have")


def _check(
    xml: str, model: pin.Model, collision_model: pin.GeometryModel, visual_model: pin.GeometryModel
) -> pin.Model:
    """The model Pinocchio builds from ``xml``; URDFError unless it is ``model`` (module doc)."""
    names = list(model.names[1:])
    try:
        parsed = parse_urdf(xml)  # the toolkit's own reader: it names what it refuses
    except URDFError as exc:
        raise URDFError(f"its URDF would not load: {exc}") from None
    if [j.name for j in parsed.joints] != names:
        read = [j.name for j in parsed.joints]
        raise URDFError(f"the URDF written from the model reads as joints {read}, not {names}")
    try:
        rebuilt = pin.buildModelFromXML(xml)
        geometry = {
            kind: pin.buildGeomFromUrdfString(rebuilt, xml, kind, package_dirs=[])
            for kind in (pin.GeometryType.COLLISION, pin.GeometryType.VISUAL)
        }
    except Exception as exc:  # Pinocchio raises RuntimeError and others
        raise URDFError(f"Pinocchio cannot build the URDF written from the model: {exc}") from exc
    if list(rebuilt.names[1:]) != names or rebuilt.nv != model.nv:
        raise URDFError(f"the URDF written from the model builds joints {list(rebuilt.names[1:])}, not {names}")
    rebuilt.gravity = pin.Motion(model.gravity)
    for key in ("lowerPositionLimit", "upperPositionLimit", "velocityLimit", "effortLimit", "damping", "friction"):
        if not np.array_equal(getattr(model, key), getattr(rebuilt, key)):
            raise URDFError(
                f"the URDF written from the model reads {key} as {getattr(rebuilt, key).tolist()}, "
                f"not {getattr(model, key).tolist()}"
            )
    ours, theirs = model.createData(), rebuilt.createData()
    zero = np.zeros(model.nv)
    for q, v in _states(model):
        _close(np.triu(pin.crba(model, ours, q)), np.triu(pin.crba(rebuilt, theirs, q)), f"M(q) at q = {q.tolist()}")
        _close(pin.rnea(model, ours, q, v, zero), pin.rnea(rebuilt, theirs, q, v, zero), f"h(q, v) at q = {q.tolist()}")
    _same_pieces(model, collision_model, geometry[pin.GeometryType.COLLISION], "collision")
    _same_pieces(model, visual_model, geometry[pin.GeometryType.VISUAL], "visual")
    return rebuilt


def _states(model: pin.Model) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(0)
    return [(rng.uniform(-np.pi, np.pi, model.nq), rng.normal(size=model.nv)) for _ in range(CHECK_STATES)]


def _same_tip(model: pin.Model, rebuilt: pin.Model, tip: str) -> bool:
    """Whether the tip a URDF reader takes in ``rebuilt`` (``default_tip``) moves with ``tip`` of ``model``."""
    ours, theirs = model.createData(), rebuilt.createData()
    a, b = model.getFrameId(tip), rebuilt.getFrameId(default_tip([f.name for f in rebuilt.frames]))
    for q, _ in _states(model):
        pin.framesForwardKinematics(model, ours, q)
        pin.framesForwardKinematics(rebuilt, theirs, q)
        p = ours.oMf[a].translation
        if np.abs(p - theirs.oMf[b].translation).max() > 1e-12 * max(1.0, float(np.abs(p).max())):
            return False
    return True
