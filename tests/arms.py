"""Random spatial arms for the tests (generated capsule links, random axes, directions and, if
asked, joint-frame rotations): shared by tests/test_spatial_kernel.py and tests/test_engines.py."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from underactuated import Arm, ArmSpec


def random_unit(rng: np.random.Generator) -> np.ndarray:
    a = rng.normal(size=3)
    return a / np.linalg.norm(a)


def spatial_urdf(rng: np.random.Generator, n: int, plane: str = "vertical", turn_frames: bool = True) -> str:
    """A generated n-link spatial arm (capsule links, random masses, COMs, inertias, friction, random
    joint axes and link directions); with ``turn_frames`` the joint frames are also turned by
    random rotations in the URDF (placements the generator does not make)."""
    lengths = rng.uniform(0.1, 0.8, n)
    passive = sorted(rng.choice(n, size=int(rng.integers(1, max(2, n // 2 + 1))), replace=False).tolist())
    spec = ArmSpec(
        lengths=tuple(lengths),
        masses=tuple(rng.uniform(0.1, 3.0, n)),
        coms=tuple(lengths * rng.uniform(0.05, 0.95, n)),
        inertias=tuple(
            tuple(
                float(x)
                for x in (
                    rng.uniform(0.02, 0.04),
                    rng.uniform(-1e-3, 1e-3),
                    rng.uniform(-1e-3, 1e-3),
                    rng.uniform(0.02, 0.04),
                    rng.uniform(-1e-3, 1e-3),
                    rng.uniform(0.02, 0.04),
                )
            )
            for _ in range(n)
        ),
        passive=tuple(passive),
        damping=tuple(rng.uniform(0.0, 0.5, n)),
        friction=tuple(rng.uniform(0.0, 0.3, n)),
        plane=plane,
        radius=0.02,
        axes=[tuple(random_unit(rng)) for _ in range(n)],
        directions=[tuple(random_unit(rng)) for _ in range(n)],
    )
    root = ET.fromstring(Arm.from_spec(spec).urdf)
    for joint in root.findall("joint"):
        if turn_frames and joint.get("type") == "revolute":
            joint.find("origin").set("rpy", " ".join(repr(float(x)) for x in rng.uniform(-math.pi, math.pi, 3)))
    return ET.tostring(root, encoding="unicode")
