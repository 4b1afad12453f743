"""Writes ``kernel/unrolled.py``: copies of ``dynamics.kinematics``, ``mass_matrix``, ``bias`` and
``torque_and_forward`` (with its LDLᵀ solve) unrolled for a fixed n, and a whole planar stage
for n joints with one passive joint (``stage_{n}p1``: kinematics, M, h, the singular test, the PSC
law, τ and the solve, M and h never leaving registers), with the same floating-point operations
in the same order as the loops (so the results are bit-identical; tests/test_kernel.py checks the
file is this generator's and compares the pieces with the loops bit for bit).

``rollout`` uses them for chains of 3 joints: ``stage_3p1`` in ``rollout_row`` for planar chains
with one passive joint (the paper arm: about 2.5 times the loops' rollouts/s), the other copies
in ``probe`` and for other splits (``torque_and_forward_3`` for spatial chains too); everything
else uses the loops. Regenerate after changing those pieces:

    python underactuated/kernel/unroll.py      # rewrites underactuated/kernel/unrolled.py (no package import)

and delete the kernel's ``__pycache__`` (numba caches by source file).
"""

from __future__ import annotations

import sys
from pathlib import Path

PATH = Path(__file__).with_name("unrolled.py")


def gen_kinematics(n: int) -> list[str]:
    L = [
        '@njit(cache=True, inline="always")',
        f"def kinematics_{n}(q, J, S):",
        "    th = 0.0",
        "    px = J[0, J_OX]",
        "    py = J[0, J_OY]",
    ]
    for i in range(n):
        if i > 0:
            L += [
                f"    px = px + (c{i - 1} * J[{i}, J_OX] - s{i - 1} * J[{i}, J_OY])",
                f"    py = py + (s{i - 1} * J[{i}, J_OX] + c{i - 1} * J[{i}, J_OY])",
            ]
        L += [
            f"    th = th + J[{i}, J_SIGN] * q[{i}]",
            f"    c{i} = math.cos(th)",
            f"    s{i} = math.sin(th)",
            f"    S[S_CS, {i}] = c{i}",
            f"    S[S_SN, {i}] = s{i}",
            f"    S[S_PX, {i}] = px",
            f"    S[S_PY, {i}] = py",
            f"    S[S_WX, {i}] = c{i} * J[{i}, J_CX] - s{i} * J[{i}, J_CY]",
            f"    S[S_WY, {i}] = s{i} * J[{i}, J_CX] + c{i} * J[{i}, J_CY]",
        ]
    return L


def gen_mass(n: int) -> list[str]:
    L = ['@njit(cache=True, inline="always")', f"def mass_matrix_{n}(J, S, M):"]
    for j in range(n):
        L += [f"    px{j} = S[S_PX, {j}]", f"    py{j} = S[S_PY, {j}]", f"    sg{j} = J[{j}, J_SIGN]"]
    L += ["    mc = 0.0", "    hx = 0.0", "    hy = 0.0", "    jc = 0.0"]
    for j in range(n - 1, -1, -1):
        if j < n - 1:
            L += [
                f"    rx = px{j + 1} - px{j}",
                f"    ry = py{j + 1} - py{j}",
                "    jc = jc + 2.0 * (rx * hx + ry * hy) + mc * (rx * rx + ry * ry)",
                "    hx = hx + mc * rx",
                "    hy = hy + mc * ry",
            ]
        L += [
            f"    m = J[{j}, J_MASS]",
            f"    wx = S[S_WX, {j}]",
            f"    wy = S[S_WY, {j}]",
            f"    jc = jc + (J[{j}, J_IZZ] + m * (wx * wx + wy * wy))",
            "    hx = hx + m * wx",
            "    hy = hy + m * wy",
            "    mc = mc + m",
            f"    jc{j} = jc",
            f"    hx{j} = hx",
            f"    hy{j} = hy",
        ]
    for j in range(n):
        for i in range(j + 1):
            L += [
                f"    val = sg{i} * sg{j} * (jc{j} + (px{j} - px{i}) * hx{j} + (py{j} - py{i}) * hy{j})",
                f"    M[{i}, {j}] = val",
                f"    M[{j}, {i}] = val",
            ]
    return L


def gen_bias(n: int) -> list[str]:
    L = ['@njit(cache=True, inline="always")', f"def bias_{n}(J, gx, gy, v, S):"]
    for j in range(n):
        L += [
            f"    px{j} = S[S_PX, {j}]",
            f"    py{j} = S[S_PY, {j}]",
            f"    wx{j} = S[S_WX, {j}]",
            f"    wy{j} = S[S_WY, {j}]",
            f"    sg{j} = J[{j}, J_SIGN]",
            f"    v{j} = v[{j}]",
        ]
    L += ["    w = 0.0", "    ax = -gx", "    ay = -gy"]
    for i in range(n):
        L += [
            f"    w = w + sg{i} * v{i}",
            "    w2 = w * w",
            f"    ax{i} = ax - w2 * wx{i}",
            f"    ay{i} = ay - w2 * wy{i}",
        ]
        if i < n - 1:
            L += [f"    ax = ax - w2 * (px{i + 1} - px{i})", f"    ay = ay - w2 * (py{i + 1} - py{i})"]
    L += ["    fx = 0.0", "    fy = 0.0", "    nz = 0.0"]
    for i in range(n - 1, -1, -1):
        L += [f"    m = J[{i}, J_MASS]", f"    gxi = m * ax{i}", f"    gyi = m * ay{i}"]
        if i < n - 1:
            L += [f"    nz = nz + ((px{i + 1} - px{i}) * fy - (py{i + 1} - py{i}) * fx)"]
        L += [
            f"    nz = nz + (wx{i} * gyi - wy{i} * gxi)",
            "    fx = fx + gxi",
            "    fy = fy + gyi",
            f"    vi = v{i}",
            "    sg = 1.0 if vi > 0.0 else (-1.0 if vi < 0.0 else (0.0 if vi == 0.0 else vi))",
            f"    S[S_H, {i}] = sg{i} * nz + (J[{i}, J_DAMP] * vi + J[{i}, J_FRIC] * sg)",
        ]
    return L


def gen_tau(n: int) -> list[str]:
    L = ['@njit(cache=True, inline="always")', f"def torque_and_forward_{n}(J, M, passive, has_limit, S):"]
    for i in range(n):
        for j in range(n):
            L += [f"    m{i}{j} = M[{i}, {j}]"]
    for j in range(n):
        L += [f"    x{j} = S[S_QDD, {j}]", f"    h{j} = S[S_H, {j}]"]
    for i in range(n):
        L += ["    s2 = 0.0"] + [f"    s2 = s2 + m{i}{j} * x{j}" for j in range(n)] + [f"    S[S_TAU, {i}] = s2 + h{i}"]
    L += [
        "    for a in range(passive.shape[0]):",
        "        S[S_TAU, passive[a]] = 0.0",
        "    saturated = False",
        "    if has_limit:",
        f"        for i in range({n}):",
        "            t = S[S_TAU, i]",
        "            lim = J[i, J_LIM]",
        "            t2 = min(max(t, -lim), lim)",
        "            if t2 != t:",
        "                saturated = True",
        "            S[S_TAU, i] = t2",
    ]
    for i in range(n):
        L += [f"    b{i} = S[S_TAU, {i}] - h{i}"]
    L += ldl_lines(n)
    L += ["    return saturated"]
    return L


def gen_select(n: int) -> list[str]:
    args = ", ".join(f"a{k}" for k in range(n))
    body = " else (".join(f"a{k} if i == {k}" for k in range(n - 1))
    return [
        '@njit(cache=True, inline="always")',
        f"def _select_{n}(i, {args}):",
        f"    return {body} else a{n - 1}" + ")" * (n - 2),
    ]


def gen_stage(n: int) -> list[str]:
    """A whole planar stage with one passive joint in locals: ``mass_matrix``, ``bias``,
    ``is_singular`` (p = 1), ``psc_accelerations`` (p = 1) and ``torque_and_forward``, in the
    loops' order; M and h never touch memory. Returns (the PSC used, singular, saturated, the
    PSC's q̈ (n values)); the physics' q̈ and τ go into S[S_QDD], S[S_TAU]."""
    sel = f"_select_{n}"

    def vec(i: str, name: str) -> str:  # name{i} for a run-time index i
        return f"{sel}({i}, " + ", ".join(f"{name}{k}" for k in range(n)) + ")"

    L = [
        '@njit(cache=True, inline="always")',
        f"def stage_{n}p1(kin, c, q, v, J, gx, gy, KP, KV, ctrl, passive, tol, has_limit, S):",
        "    if kin:  # kinematics_n's operations, kept in locals (the stages between samples)",
        "        th = 0.0",
        "        px = J[0, J_OX]",
        "        py = J[0, J_OY]",
    ]
    for i in range(n):
        if i > 0:
            L += [
                f"        px = px + (c{i - 1} * J[{i}, J_OX] - s{i - 1} * J[{i}, J_OY])",
                f"        py = py + (s{i - 1} * J[{i}, J_OX] + c{i - 1} * J[{i}, J_OY])",
            ]
        L += [
            f"        th = th + J[{i}, J_SIGN] * q[{i}]",
            f"        c{i} = math.cos(th)",
            f"        s{i} = math.sin(th)",
            f"        px{i} = px",
            f"        py{i} = py",
            f"        wx{i} = c{i} * J[{i}, J_CX] - s{i} * J[{i}, J_CY]",
            f"        wy{i} = s{i} * J[{i}, J_CX] + c{i} * J[{i}, J_CY]",
        ]
    L += ["    else:  # the sample's kinematics, in S"]
    for j in range(n):
        L += [
            f"        px{j} = S[S_PX, {j}]",
            f"        py{j} = S[S_PY, {j}]",
            f"        wx{j} = S[S_WX, {j}]",
            f"        wy{j} = S[S_WY, {j}]",
        ]
    for j in range(n):
        L += [f"    sg{j} = J[{j}, J_SIGN]", f"    v{j} = v[{j}]"]
    # mass_matrix
    L += ["    mc = 0.0", "    hx = 0.0", "    hy = 0.0", "    jc = 0.0"]
    for j in range(n - 1, -1, -1):
        if j < n - 1:
            L += [
                f"    rx = px{j + 1} - px{j}",
                f"    ry = py{j + 1} - py{j}",
                "    jc = jc + 2.0 * (rx * hx + ry * hy) + mc * (rx * rx + ry * ry)",
                "    hx = hx + mc * rx",
                "    hy = hy + mc * ry",
            ]
        L += [
            f"    m = J[{j}, J_MASS]",
            f"    jc = jc + (J[{j}, J_IZZ] + m * (wx{j} * wx{j} + wy{j} * wy{j}))",
            f"    hx = hx + m * wx{j}",
            f"    hy = hy + m * wy{j}",
            "    mc = mc + m",
            f"    jc{j} = jc",
            f"    hx{j} = hx",
            f"    hy{j} = hy",
        ]
    for j in range(n):
        for i in range(j + 1):
            L += [f"    m{i}{j} = sg{i} * sg{j} * (jc{j} + (px{j} - px{i}) * hx{j} + (py{j} - py{i}) * hy{j})"]
            if i != j:
                L += [f"    m{j}{i} = m{i}{j}"]
    # bias
    L += ["    w = 0.0", "    ax = -gx", "    ay = -gy"]
    for i in range(n):
        L += [
            f"    w = w + sg{i} * v{i}",
            "    w2 = w * w",
            f"    ax{i} = ax - w2 * wx{i}",
            f"    ay{i} = ay - w2 * wy{i}",
        ]
        if i < n - 1:
            L += [f"    ax = ax - w2 * (px{i + 1} - px{i})", f"    ay = ay - w2 * (py{i + 1} - py{i})"]
    L += ["    fx = 0.0", "    fy = 0.0", "    nz = 0.0"]
    for i in range(n - 1, -1, -1):
        L += [f"    m = J[{i}, J_MASS]", f"    gxi = m * ax{i}", f"    gyi = m * ay{i}"]
        if i < n - 1:
            L += [f"    nz = nz + ((px{i + 1} - px{i}) * fy - (py{i + 1} - py{i}) * fx)"]
        L += [
            f"    nz = nz + (wx{i} * gyi - wy{i} * gxi)",
            "    fx = fx + gxi",
            "    fy = fy + gyi",
            f"    vi = v{i}",
            "    sg = 1.0 if vi > 0.0 else (-1.0 if vi < 0.0 else (0.0 if vi == 0.0 else vi))",
            f"    h{i} = sg{i} * nz + (J[{i}, J_DAMP] * vi + J[{i}, J_FRIC] * sg)",
        ]
    # is_singular (one passive joint p; the free joint u = ctrl[c, n])
    L += ["    p = passive[0]"]
    L += [f"    mp{j} = {sel}(p, " + ", ".join(f"m{a}{j}" for a in range(n)) + ")" for j in range(n)]  # M[p, j]
    L += [
        "    singular = False",
        f"    if ctrl[c, 0] == 0 and abs({vec(f'ctrl[c, {n}]', 'mp')}) < tol * {vec('p', 'mp')}:",
        "        c = 0",
        "        singular = True",
    ]
    # psc_accelerations (regulated ctrl[c, 1..n-1], free u)
    L += [f"    pd{j} = KP[c, {j}] * (J[{j}, J_GQ] - q[{j}]) + KV[c, {j}] * (0.0 - v{j})" for j in range(n)]
    L += [f"    u = ctrl[c, {n}]", "    s2 = 0.0"]
    for k in range(n - 1):
        L += [f"    r = ctrl[c, {1 + k}]", f"    s2 = s2 + {vec('r', 'mp')} * {vec('r', 'pd')}"]
    L += [f"    xu = (-{vec('p', 'h')} - s2) / {vec('u', 'mp')}"]
    L += [f"    x{j} = xu if u == {j} else pd{j}" for j in range(n)]
    # torque_and_forward
    for i in range(n):
        L += ["    s2 = 0.0"] + [f"    s2 = s2 + m{i}{j} * x{j}" for j in range(n)] + [f"    t{i} = s2 + h{i}"]
    L += [f"    t{i} = 0.0 if p == {i} else t{i}" for i in range(n)]
    L += ["    saturated = False", "    if has_limit:"]
    for i in range(n):
        L += [
            f"        lim = J[{i}, J_LIM]",
            f"        tt = min(max(t{i}, -lim), lim)",
            f"        if tt != t{i}:",
            "            saturated = True",
            f"        t{i} = tt",
        ]
    L += [f"    S[S_TAU, {i}] = t{i}" for i in range(n)]
    L += [f"    b{i} = t{i} - h{i}" for i in range(n)]
    L += ldl_lines(n)
    L += ["    return c, singular, saturated, " + ", ".join(f"x{j}" for j in range(n))]
    return L


def ldl_lines(n: int) -> list[str]:
    """``ldl_solve`` on locals m{i}{j} and b{i}, in its order: d_j, inv_j, L[i][j], W (= L[j+1, k]
    D[k]) for the next pivot; the solution into S[S_QDD]."""
    L: list[str] = []
    for j in range(n):
        L += [f"    d = m{j}{j}"]
        for k in range(j):
            L += [f"    d = d - l{j}{k} * w{k}"]
        L += ([f"    d{j} = d"] if j < n - 1 else []) + [f"    inv{j} = 1.0 / d if d > 0.0 else math.nan"]
        for i in range(j + 1, n):
            L += (
                [f"    s = m{i}{j}"]
                + [f"    s = s - l{i}{k} * (l{j}{k} * d{k})" for k in range(j)]
                + [f"    l{i}{j} = s * inv{j}"]
            )
        if j + 1 < n:
            L += [f"    w{k} = l{j + 1}{k} * d{k}" for k in range(j + 1)]
    for i in range(n):
        L += [f"    s = b{i}"] + [f"    s = s - l{i}{k} * y{k}" for k in range(i)] + [f"    y{i} = s"]
    for i in range(n - 1, -1, -1):
        L += [f"    s = y{i} * inv{i}"] + [f"    s = s - l{k}{i} * y{k}" for k in range(i + 1, n)] + [f"    y{i} = s"]
    L += [f"    S[S_QDD, {i}] = y{i}" for i in range(n)]
    return L


HEAD = '''"""Generated by ``python underactuated/kernel/unroll.py`` (do not edit): n-unrolled scalar copies of
``dynamics.kinematics``, ``mass_matrix``, ``bias`` and ``torque_and_forward``, and a whole stage with one
passive joint, the same operations in the same order."""

import math

from numba import njit

{IMPORTS}
'''


NAMES = (
    "J_CX",
    "J_CY",
    "J_DAMP",
    "J_FRIC",
    "J_GQ",
    "J_IZZ",
    "J_LIM",
    "J_MASS",
    "J_OX",
    "J_OY",
    "J_SIGN",
    "S_CS",
    "S_H",
    "S_PX",
    "S_PY",
    "S_QDD",
    "S_SN",
    "S_TAU",
    "S_WX",
    "S_WY",
)


def source(sizes: tuple[int, ...] = (3,)) -> str:
    """The text of ``unrolled.py`` for chains of ``sizes`` links (``rollout`` imports the n = 3
    names; each size adds a few seconds to the kernel's first compilation)."""
    imports = "from .params import (\n" + "".join(f"    {name},\n" for name in NAMES) + ")"
    parts = [HEAD.replace("{IMPORTS}", imports).rstrip("\n")]
    for n in sizes:
        for gen in (gen_kinematics, gen_mass, gen_bias, gen_tau, gen_select, gen_stage):
            parts += ["", ""] + gen(n)
    return "\n".join(parts) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write ``unrolled.py`` (``--check``: exit 1 if it differs from what would be written)."""
    args = sys.argv[1:] if argv is None else argv
    text = source()
    if "--check" in args:
        return 0 if PATH.read_text() == text else 1
    PATH.write_text(text)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
