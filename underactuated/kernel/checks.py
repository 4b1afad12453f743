"""The kernel's pieces at given states, and the construction-time checks that they equal the
source of truth: M(q), h(q, v) and the tip against Pinocchio, the PSC law and its singular test
against ``PSCFamily.accelerations``, link–obstacle distances against coal.

A check that fails raises ``FastPathUnavailable`` naming the quantity, the error and the
tolerance; ``CompiledEngine`` then refuses to score.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..exceptions import FastPathUnavailable
from ..robot.collision import COAL_BOX_TOLERANCE, Scene
from ..robot.model import Arm
from ..sim.controllers import PSCFamily
from .params import (
    J_GQ,
    KIND_BOX,
    ChainParams,
    GeometryParams,
    SpatialParams,
    chain_params,
    geometry_params,
    kernel_chain,
    kernel_scene,
    probe_chain,
)
from .rollout import probe

__all__ = [
    "BOX_TOLERANCE",
    "DISTANCE_TOLERANCE",
    "DYNAMICS_TOLERANCE",
    "chain_dynamics",
    "chain_geometry",
    "compiled_available",
]

#: Agreement required between the kernel's M, h, tip and Pinocchio's (relative to max(1, |·|)).
DYNAMICS_TOLERANCE = 1e-10
#: Agreement of circle/sphere/capsule distances with coal checked at construction, m.
DISTANCE_TOLERANCE = 1e-9
#: Agreement of box distances with coal, m (coal's GJK accuracy; the kernel is exact).
BOX_TOLERANCE = COAL_BOX_TOLERANCE
#: Agreement of the kernel's PSC accelerations with ``PSCFamily.accelerations`` (relative).
PSC_TOLERANCE = 1e-9


# ---------------------------------------------------------------------------------- the kernel's pieces
def _probe(
    chain: ChainParams | SpatialParams, geometry: GeometryParams | None, q: np.ndarray, v: np.ndarray | None = None
) -> tuple[np.ndarray, ...]:
    """``rollout.probe`` with a dummy collocated controller (last joint passive, zero gains)."""
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=float)
    v = np.zeros_like(q) if v is None else np.ascontiguousarray(np.atleast_2d(v), dtype=float)
    return probe(
        q,
        v,
        np.zeros(q.shape[0], dtype=np.int64),
        probe_chain(chain),
        kernel_scene(geometry, chain.n, spatial=isinstance(chain, SpatialParams)),
    )


def chain_dynamics(chain: ChainParams | SpatialParams, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's M (B, n, n) and h (B, n) at states q, v (B, n) (kg m², N m)."""
    M, h, *_ = _probe(chain, None, q, v)
    return M, h


def chain_geometry(
    chain: ChainParams | SpatialParams, geometry: GeometryParams | None, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's min signed link–obstacle distance (B,) (inf without obstacles) and tip
    position at states q (B, n): (B, 2) plane coordinates for a planar chain, (B, 3) world
    coordinates for a spatial one, m."""
    out = _probe(chain, geometry, q)
    return out[6], out[7]


# ---------------------------------------------------------------------------------- the checks
def check_dynamics(arm: Arm, chain: ChainParams | SpatialParams, rng: np.random.Generator, states: int = 8) -> None:
    """The kernel's M, h and tip against Pinocchio's at random states (``DYNAMICS_TOLERANCE``)."""
    n = arm.n
    kind = "spatial" if isinstance(chain, SpatialParams) else "planar"
    q = rng.uniform(-math.pi, math.pi, (states, n))
    v = rng.normal(0.0, 2.0, (states, n))
    M, h = chain_dynamics(chain, q, v)
    _, tip = chain_geometry(chain, None, q)
    for name, ours, ref in (
        ("M(q)", M, arm.mass_matrix(q)),
        ("h(q, v)", h, arm.bias(q, v)),
        ("tip position", tip, arm.tip_position(q)),
    ):
        err = float(np.max(np.abs(ours - ref)))
        scale = max(1.0, float(np.max(np.abs(ref))))
        if not err <= DYNAMICS_TOLERANCE * scale:
            raise FastPathUnavailable(
                f"{arm.name}: the {kind} kernel's {name} differs from Pinocchio's by {err:.3g} "
                f"(allowed {DYNAMICS_TOLERANCE:g} x {scale:.3g})"
            )


def check_psc(
    arm: Arm,
    family: PSCFamily,
    J: np.ndarray,
    chain: ChainParams | SpatialParams,
    ctrl: np.ndarray,
    rng: np.random.Generator,
    states: int = 24,
) -> None:
    """The kernel's PSC law and singular test (joint table ``J``, PSC table ``ctrl``) against
    ``PSCFamily.accelerations`` at random states, for several ``singular_tol``."""
    n, P = arm.n, list(arm.passive)
    q = rng.uniform(-math.pi, math.pi, (states, n))
    v = rng.normal(0.0, 2.0, (states, n))
    index = rng.integers(0, len(family), states)
    M, h = arm.mass_matrix(q), arm.bias(q, v)
    passive = np.array(P, dtype=np.int64)
    goal = J[:, J_GQ].copy()
    scene = kernel_scene(None, n, spatial=isinstance(chain, SpatialParams))
    for tol in sorted({family.singular_tol, 1e-3, 1e-2, 0.1, 0.3, 1.0, 3.0}):
        fam = dataclasses.replace(family, singular_tol=tol)
        ref_qdd, ref_sing = fam.accelerations(index, q, v, M[:, P, :], h[:, P], goal)
        _, _, qdd, sing, *_ = probe(q, v, index, kernel_chain(chain, J, ctrl, passive, tol), scene)
        if not np.array_equal(sing, ref_sing):
            raise FastPathUnavailable(
                f"the kernel's singular test differs from PSCFamily.accelerations at singular_tol = {tol:g} "
                f"({int(np.count_nonzero(sing != ref_sing))} of {states} random states)"
            )
        err = float(np.max(np.abs(qdd - ref_qdd) / np.maximum(1.0, np.abs(ref_qdd))))
        if not err <= PSC_TOLERANCE:
            raise FastPathUnavailable(
                f"the kernel's PSC accelerations differ from PSCFamily.accelerations by {err:.3g} (relative)"
            )


def check_distances(
    arm: Arm,
    chain: ChainParams | SpatialParams,
    geo: GeometryParams,
    scene: Scene,
    rng: np.random.Generator,
    states: int = 8,
) -> None:
    """The kernel's distance to each obstacle against coal's at random states
    (``DISTANCE_TOLERANCE``; boxes ``BOX_TOLERANCE``)."""
    if geo.obstacles.shape[0] == 0:
        return
    q = rng.uniform(-math.pi, math.pi, (states, arm.n))
    dist = scene.distances(q)  # (S, links, obstacles)
    for k in range(geo.obstacles.shape[0]):
        ours, _ = chain_geometry(chain, GeometryParams(geo.links, geo.obstacles[k : k + 1], geo.spatial), q)
        ref = dist[:, :, k].min(axis=1)
        tol = BOX_TOLERANCE if geo.kinds[k] == KIND_BOX else DISTANCE_TOLERANCE
        err = float(np.max(np.abs(ours - ref)))
        if not err <= tol:
            raise FastPathUnavailable(
                f"the kernel's distance to obstacle {k} ({scene.obstacles[k].shape}) differs from coal's "
                f"by {err:.3g} m (allowed {tol:g} m)"
            )


def self_check(
    arm: Arm,
    family: PSCFamily,
    scene: Scene | None,
    chain: ChainParams | SpatialParams,
    geometry: GeometryParams,
    J: np.ndarray,
    ctrl: np.ndarray,
    seed: int,
) -> None:
    """Every check above, in order, with random states drawn from ``seed``.

    Raises:
        FastPathUnavailable: a check failed (the reason says which and by how much).
    """
    rng = np.random.default_rng(seed)
    check_dynamics(arm, chain, rng)
    check_psc(arm, family, J, chain, ctrl, rng)
    if scene is not None:
        check_distances(arm, chain, geometry, scene, rng)


def compiled_available(arm: Arm, scene: Scene | None = None) -> tuple[bool, str]:
    """Whether the compiled kernel models ``arm`` (and the obstacles of ``scene``).

    Structural checks only (serial revolute chain, capsule links, primitive obstacles);
    ``CompiledEngine`` also checks the numbers against Pinocchio and coal.

    Returns:
        ``(True, "")`` or ``(False, reason)``.
    """
    try:
        chain_params(arm)
        geometry_params(arm, scene)
    except FastPathUnavailable as exc:
        return False, exc.reason
    return True, ""
