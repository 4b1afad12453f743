"""Figures like the paper's: GA history (Fig. 4), joint angles and velocities (Figs. 5–6, 9–10),
a stroboscopic motion diagram with obstacles and desired path (Figs. 7, 8, 11), and the PSC
timeline. Each function returns a matplotlib ``Figure``; nothing is shown."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from .rundir import atomic_write

if TYPE_CHECKING:
    from .collision import Obstacle
    from .model import Arm
    from .results import Generation, Result
    from .simulate import Trajectory


def plot_history(history: Sequence[Generation]) -> Figure:
    """Best objective per generation (log scale), and the feasible fraction."""
    fig, ax = plt.subplots(figsize=(6, 3.5), constrained_layout=True)
    gen = [h.generation for h in history]
    best = [h.best_objective for h in history]
    feasible = [h.best_violation <= 0 for h in history]
    ax.semilogy(gen, best, color="C0", label="best objective")
    if not all(feasible):
        ax.scatter(
            [g for g, f in zip(gen, feasible) if not f],
            [b for b, f in zip(best, feasible) if not f],
            color="C3",
            s=8,
            label="best is infeasible",
            zorder=3,
        )
    ax.set_xlabel("generation")
    ax.set_ylabel("objective")
    ax2 = ax.twinx()
    ax2.plot(gen, [h.feasible_fraction for h in history], color="C2", alpha=0.6, label="feasible fraction")
    ax2.set_ylim(0, 1.05)
    ax2.set_ylabel("feasible fraction")
    stage_of = [h.stage for h in history]
    for i in range(1, len(stage_of)):  # where a later stage (CMA-ES, polish) begins
        if stage_of[i] != stage_of[i - 1]:
            ax.axvline(gen[i], color="0.5", lw=0.8, ls=":")
            ax.text(gen[i], 1.0, f" {stage_of[i]}", transform=ax.get_xaxis_transform(), fontsize=7, va="top")
    ax.set_title("search history" if len(set(stage_of)) > 1 else "GA history")
    lines = ax.get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], loc="upper right", fontsize=8)
    return fig


def plot_joints(tr: Trajectory, goal: np.ndarray | None = None, passive: Sequence[int] = ()) -> Figure:
    """Joint angles (rad) and velocities (rad/s) against time."""
    n = tr.q.shape[1]
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True, constrained_layout=True)
    for j in range(n):
        style = "--" if j in passive else "-"
        axes[0].plot(tr.t, tr.q[:, j], style, color=f"C{j}", label=f"q{j + 1}" + (" (passive)" if j in passive else ""))
        axes[1].plot(tr.t, tr.v[:, j], style, color=f"C{j}", label=f"dq{j + 1}")
        if goal is not None:
            axes[0].axhline(goal[j], color=f"C{j}", lw=0.6, ls=":")
    axes[0].set_ylabel("joint angle [rad]")
    axes[1].set_ylabel("joint velocity [rad/s]")
    axes[1].set_xlabel("time [s]")
    axes[0].legend(fontsize=8, ncol=min(n, 4))
    axes[1].legend(fontsize=8, ncol=min(n, 4))
    return fig


def _draw_obstacle(ax, ob: Obstacle) -> None:
    c = np.array(ob.center[:2])
    if ob.shape in ("circle", "sphere"):
        ax.add_patch(Circle(c, ob.radius, color="0.3", alpha=0.6))
        return
    ca, sa = np.cos(ob.angle), np.sin(ob.angle)
    R = np.array([[ca, -sa], [sa, ca]])
    if ob.shape == "box":
        hx, hy = ob.size[0] / 2, ob.size[1] / 2
        corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]) @ R.T + c
        ax.add_patch(Polygon(corners, color="0.3", alpha=0.6))
    else:
        a, b = c - R[:, 0] * ob.length / 2, c + R[:, 0] * ob.length / 2
        ax.plot(*np.stack([a, b]).T, color="0.3", alpha=0.6, lw=2, solid_capstyle="round")
        for p in (a, b):
            ax.add_patch(Circle(p, ob.radius, color="0.3", alpha=0.6))
        ax.add_patch(
            Polygon(
                np.stack(
                    [a + R[:, 1] * ob.radius, b + R[:, 1] * ob.radius, b - R[:, 1] * ob.radius, a - R[:, 1] * ob.radius]
                ),
                color="0.3",
                alpha=0.6,
            )
        )


def plot_motion(
    arm: Arm,
    tr: Trajectory,
    obstacles: Sequence[Obstacle] = (),
    path: np.ndarray | None = None,
    frames: int = 25,
) -> Figure:
    """Stroboscopic diagram of the arm in its plane, with obstacles, desired path and tip trace."""
    fig, ax = plt.subplots(figsize=(6, 6), constrained_layout=True)
    idx = np.unique(np.linspace(0, len(tr.t) - 1, frames).round().astype(int))
    pts = arm.to_plane(arm.frame_positions(tr.q[idx]))[..., :2]
    for k, p in enumerate(pts):
        shade = 0.25 + 0.75 * k / max(len(pts) - 1, 1)
        ax.plot(p[:, 0], p[:, 1], "-", color=plt.cm.viridis(shade), lw=1.2, alpha=0.8)
        ax.plot(p[:-1, 0], p[:-1, 1], "o", color=plt.cm.viridis(shade), ms=2.5)
    for j in arm.passive:
        ax.plot(
            pts[-1, j, 0],
            pts[-1, j, 1],
            "o",
            mfc="none",
            mec="C3",
            ms=7,
            label="passive joint" if j == arm.passive[0] else None,
        )
    tip = tr.tip if tr.tip is not None else arm.tip_position(tr.q)
    ax.plot(tip[:, 0], tip[:, 1], color="C1", lw=1, label="tip trace")
    if path is not None:
        ax.plot(path[:, 0], path[:, 1], "k--", lw=1, label="desired path")
    for ob in obstacles:
        _draw_obstacle(ax, ob)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("motion (dark: start, light: end)")
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    return fig


def plot_timeline(tr: Trajectory, n_psc: int, schedule: dict | None = None) -> Figure:
    """The PSC in force over time; with a searched ``schedule`` (``SearchSpace.describe``) also
    its switching instants (dotted) and gains (kp, kv scales of PSC 1 in the title)."""
    fig, ax = plt.subplots(figsize=(7, 2.4), constrained_layout=True)
    ax.step(tr.t, tr.active + 1, where="post", color="C0")
    ax.set_yticks(range(1, n_psc + 1))
    ax.set_ylabel("PSC (law)")
    ax.set_xlabel("time [s]")
    ax.set_ylim(0.5, n_psc + 0.5)
    title = "active partly stable controller"
    if schedule is not None and schedule.get("durations_mode") == "free":
        for t in schedule["switching_times"]:
            ax.axvline(t, color="0.6", lw=0.6, ls=":")
        title += ", searched switching instants (dotted)"
    if schedule is not None and schedule.get("gains_mode", "fixed") != "fixed":
        kp = np.round(np.asarray(schedule["kp"][0]), 2).tolist()
        kv = np.round(np.asarray(schedule["kv"][0]), 2).tolist()
        title += f"\nsearched gains ({schedule['gains_mode']}), PSC 1: kp {kp}, kv {kv}"
    ax.set_title(title, fontsize=9)
    return fig


def render_figures(result: Result) -> dict[str, bytes]:
    """The four figures of a result (``ga_history.png`` only with a history) as PNG bytes, by
    file name; nothing is written."""
    import io

    sc = result.scenario
    makers = {
        "ga_history.png": (lambda: plot_history(result.history)) if result.history else None,
        "joints.png": lambda: plot_joints(result.trajectory, np.asarray(sc.goal), sc.arm.passive),
        "motion.png": lambda: plot_motion(sc.arm, result.trajectory, sc.obstacles, sc.path_points),
        "psc_timeline.png": lambda: plot_timeline(result.trajectory, sc.n_psc, result.metrics.get("schedule")),
    }
    rendered = {}
    for name, make in makers.items():
        if make is None:
            continue
        fig = make()
        try:
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=110)
        finally:
            plt.close(fig)
        rendered[name] = buf.getvalue()
    return rendered


def save_figures(result: Result, out) -> list[str]:
    """Write the four figures of a result as PNG into ``out``, each through a temporary file
    moved into place (a symlink at a figure's name is replaced, not followed); return their file
    names. ``results.save_result`` uses ``render_figures`` and writes them itself, before
    ``result.json``."""
    from pathlib import Path

    out = Path(out)
    written = []
    for name, data in render_figures(result).items():
        atomic_write(out / name, data)
        written.append(name)
    return written
