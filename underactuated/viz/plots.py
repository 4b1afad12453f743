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
from matplotlib.ticker import MaxNLocator

from ..exceptions import UnderactuatedError
from ..rundir import atomic_write, os_reason

if TYPE_CHECKING:
    from pathlib import Path

    from ..robot.collision import Obstacle
    from ..robot.model import Arm
    from ..sim.simulate import Trajectory
    from .protocol import GenerationLike, RunLike


def plot_history(history: Sequence[GenerationLike]) -> Figure:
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
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # generations (and stage batches) are whole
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


def plot_joints(
    tr: Trajectory,
    goal: np.ndarray | None = None,
    passive: Sequence[int] = (),
    names: Sequence[str] | None = None,
    torque_limit: np.ndarray | None = None,
) -> Figure:
    """Joint angles (rad), velocities (rad/s) and the active joints' torques (N m, with the
    torque limits dashed when set) against time; joints by ``names`` (default q1..qn)."""
    n = tr.q.shape[1]
    names = list(names) if names is not None else [f"q{j + 1}" for j in range(n)]
    fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True, constrained_layout=True)
    for j in range(n):
        style = "--" if j in passive else "-"
        axes[0].plot(tr.t, tr.q[:, j], style, color=f"C{j}", label=names[j] + (" (passive)" if j in passive else ""))
        axes[1].plot(tr.t, tr.v[:, j], style, color=f"C{j}", label=names[j])
        if goal is not None:
            axes[0].axhline(goal[j], color=f"C{j}", lw=0.6, ls=":")
        if j not in passive:  # τ_P = 0: only the actuated joints have a torque to show
            axes[2].plot(tr.t, tr.tau[:, j], color=f"C{j}", label=names[j])
            if torque_limit is not None and np.isfinite(torque_limit[j]):
                for sign in (1, -1):
                    axes[2].axhline(sign * torque_limit[j], color=f"C{j}", lw=0.8, ls="--")
    axes[0].set_ylabel("joint angle [rad]")
    axes[1].set_ylabel("joint velocity [rad/s]")
    axes[2].set_ylabel("torque [N m]")
    axes[2].set_title("active joints" + (" (limits dashed)" if torque_limit is not None else ""), fontsize=8)
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.legend(fontsize=8, ncol=min(n, 4))
    return fig


def _draw_obstacle(ax, ob: Obstacle) -> None:
    c = np.array(ob.center[:2])
    if ob.shape in ("circle", "sphere"):
        ax.add_patch(Circle((float(c[0]), float(c[1])), ob.radius, color="0.3", alpha=0.6))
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
            ax.add_patch(Circle((float(p[0]), float(p[1])), ob.radius, color="0.3", alpha=0.6))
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
    """Stroboscopic diagram of the arm in its plane, with obstacles, desired path and tip trace
    (a spatial arm: in 3-D, world x, y, z)."""
    idx = np.unique(np.linspace(0, len(tr.t) - 1, frames).round().astype(int))
    if not arm.planar:
        return _plot_motion_3d(arm, tr, idx, obstacles, path)
    fig, ax = plt.subplots(figsize=(6, 6), constrained_layout=True)
    pts = arm.to_plane(arm.frame_positions(tr.q[idx]))[..., :2]
    for k, p in enumerate(pts):
        shade = 0.25 + 0.75 * k / max(len(pts) - 1, 1)
        ax.plot(p[:, 0], p[:, 1], "-", color=plt.cm.viridis(shade), lw=1.2, alpha=0.8, gid="pose")
        ax.plot(p[:-1, 0], p[:-1, 1], "o", color=plt.cm.viridis(shade), ms=2.5, gid="pose")
    for j in arm.passive:
        ax.plot(
            pts[-1, j, 0],
            pts[-1, j, 1],
            "o",
            mfc="none",
            mec="C3",
            ms=7,
            label="passive joint" if j == arm.passive[0] else None,
            gid="pose",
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


def _plot_motion_3d(
    arm: Arm, tr: Trajectory, idx: np.ndarray, obstacles: Sequence[Obstacle], path: np.ndarray | None
) -> Figure:
    """``plot_motion`` of a spatial arm: the links in world coordinates on 3-D axes."""
    fig = plt.figure(figsize=(6.5, 6), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    pts = arm.frame_positions(tr.q[idx])
    for k, p in enumerate(pts):
        shade = 0.25 + 0.75 * k / max(len(pts) - 1, 1)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], "-", color=plt.cm.viridis(shade), lw=1.2, alpha=0.8, gid="pose")
    for j in arm.passive:
        ax.scatter(
            *pts[-1, j],
            facecolors="none",
            edgecolors="C3",
            s=40,
            label="passive joint" if j == arm.passive[0] else None,
            gid="pose",
        )
    tip = arm.frame_positions(tr.q, [arm.tip_frame])[:, 0]
    ax.plot(tip[:, 0], tip[:, 1], tip[:, 2], color="C1", lw=1, label="tip trace")
    if path is not None and path.shape[1] == 3:
        ax.plot(path[:, 0], path[:, 1], path[:, 2], "k--", lw=1, label="desired path")
    for ob in obstacles:
        c = np.r_[np.asarray(ob.center, dtype=float), 0.0][:3]
        ax.scatter(*c, color="0.3", s=60, alpha=0.6, label=f"{ob.shape} (centre)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("motion in 3-D, world frame (dark: start, light: end)")
    ax.legend(fontsize=8, loc="best")
    return fig


#: Movie formats ``animate_motion`` writes (MP4 needs an ffmpeg: ``ffmpeg_path``).
MOVIE_FORMATS = (".gif", ".mp4")
#: What to install for MP4s when no ffmpeg is found.
FFMPEG_HINT = (
    "an MP4 needs ffmpeg: pip install imageio-ffmpeg (its wheel bundles one; the [movie] extra, "
    'python3 -m pip install ".[movie]" in a source checkout), or put ffmpeg on the PATH (apt install ffmpeg); '
    "a .gif needs nothing"
)


def ffmpeg_path() -> str | None:
    """The ffmpeg that writes MP4s: the one the ``imageio-ffmpeg`` wheel bundles when that is
    installed, else matplotlib's ``animation.ffmpeg_path`` (default ``ffmpeg``) if it is on the
    PATH; None when there is neither."""
    import shutil

    try:
        import imageio_ffmpeg  # the optional [movie] extra: an ffmpeg binary inside a wheel

        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except (ImportError, RuntimeError):  # not installed, or its binary is missing on this platform
        return shutil.which(str(plt.rcParams["animation.ffmpeg_path"]))


def animate_motion(result: RunLike, path, fps: float = 20.0, speed: float = 1.0) -> Path:
    """A movie of the motion without a browser: GIF (Pillow) or MP4 (ffmpeg: ``ffmpeg_path``), by
    ``path``'s suffix, at ``fps`` frames per second and ``speed`` times real time; planar arms in their
    plane with obstacles, desired path and tip trace. Returns the path written."""
    from pathlib import Path

    from matplotlib import animation

    from .scene import check_playback

    path = Path(path)
    if path.suffix.lower() not in MOVIE_FORMATS:
        raise UnderactuatedError(f"movie file {str(path)!r}: the name must end in {' or '.join(MOVIE_FORMATS)}")
    tr, sc = result.trajectory, result.scenario
    check_playback(float(tr.t[-1] - tr.t[0]), speed, fps)
    gif = path.suffix.lower() == ".gif"
    ffmpeg = None if gif else ffmpeg_path()
    if not gif and ffmpeg is None:
        raise UnderactuatedError(FFMPEG_HINT)
    times = np.arange(tr.t[0], tr.t[-1] + 1e-12, speed / fps)
    idx = np.searchsorted(tr.t, times).clip(0, len(tr.t) - 1)
    arm = sc.arm
    fig = plot_motion(arm, tr, sc.obstacles, sc.path_points, frames=2)  # the scene, then the arm moves in it
    ax = fig.axes[0]
    for artist in [*ax.lines, *ax.collections]:  # the stroboscopic poses go; the scene stays; the arm moves
        if artist.get_gid() == "pose":
            artist.remove()
    planar = arm.planar
    pts = arm.to_plane(arm.frame_positions(tr.q[idx]))[..., :2] if planar else arm.frame_positions(tr.q[idx])
    P = list(arm.passive)
    (links,) = ax.plot(*pts[0].T, "-o", color="C0", lw=2.5, ms=4, label="arm")
    (passive,) = ax.plot(*pts[0, P].T, "o", mfc="none", mec="C3", ms=9, label="passive joint")
    ax.set_title(f"{sc.name}: the motion at {speed:g}x real time")
    ax.legend(fontsize=8, loc="best")
    label = (
        ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top")
        if planar
        else ax.text2D(  # type: ignore[attr-defined]
            0.02, 0.97, "", transform=ax.transAxes
        )
    )

    def draw(k: int):
        if planar:
            links.set_data(pts[k, :, 0], pts[k, :, 1])
            passive.set_data(pts[k, P, 0], pts[k, P, 1])
        else:
            links.set_data_3d(pts[k, :, 0], pts[k, :, 1], pts[k, :, 2])  # type: ignore[attr-defined]
            passive.set_data_3d(pts[k, P, 0], pts[k, P, 1], pts[k, P, 2])  # type: ignore[attr-defined]
        label.set_text(f"t = {tr.t[idx[k]]:.2f} s   PSC {int(tr.active[idx[k]])}")
        return links, passive, label

    movie = animation.FuncAnimation(fig, draw, frames=len(idx), blit=False)
    try:
        with plt.rc_context({} if ffmpeg is None else {"animation.ffmpeg_path": ffmpeg}):  # read as it starts
            writer = animation.PillowWriter(fps=fps) if gif else animation.FFMpegWriter(fps=fps)  # type: ignore[arg-type]
            movie.save(str(path), writer=writer)
    finally:
        plt.close(fig)
    return path


def plot_timeline(
    tr: Trajectory, n_psc: int, schedule: dict | None = None, labels: Sequence[str] | None = None
) -> Figure:
    """The PSC in force over time, numbered from 0 as the genes, ``result.json`` and the viewer
    number them (``labels``: a tick label per PSC, e.g. the joints it regulates); with a
    searched ``schedule`` (``SearchSpace.describe``) also its switching instants (dotted) and
    gains (kp, kv scales of PSC 0 in the title)."""
    fig, ax = plt.subplots(figsize=(7, min(0.9 + 0.35 * max(n_psc, 3), 9.0)), constrained_layout=True)
    ax.step(tr.t, tr.active, where="post", color="C0")
    every = max(1, n_psc // 24)  # at most about 24 labelled ticks
    ticks = list(range(0, n_psc, every))
    names = labels if labels is not None else [str(k) for k in range(n_psc)]
    ax.set_yticks(ticks, [names[k] for k in ticks], fontsize=8)
    ax.set_ylabel("PSC (gene)")
    ax.set_xlabel("time [s]")
    ax.set_ylim(-0.5, n_psc - 0.5)
    title = "active partly stable controller"
    if schedule is not None and schedule.get("durations_mode") == "free":
        for t in schedule["switching_times"]:
            ax.axvline(t, color="0.6", lw=0.6, ls=":")
        title += ", searched switching instants (dotted)"
    if schedule is not None and schedule.get("gains_mode", "fixed") != "fixed":
        kp = np.round(np.asarray(schedule["kp"][0]), 2).tolist()
        kv = np.round(np.asarray(schedule["kv"][0]), 2).tolist()
        title += f"\nsearched gains ({schedule['gains_mode']}), PSC 0: kp {kp}, kv {kv}"
    ax.set_title(title, fontsize=9)
    return fig


def psc_labels(family) -> list[str]:
    """A label per PSC: its index and the joints it regulates, e.g. ``"1: joint1, joint3"``."""
    names = family.arm.joint_names
    return [
        f"{c.index}: {', '.join(names[i] for i in c.regulated)}" + (" (coll.)" if c.collocated else "") for c in family
    ]


#: Formats ``render_figures`` and ``save_figures`` write.
FIGURE_FORMATS = ("png", "pdf", "svg")


def render_figures(result: RunLike, fmt: str = "png") -> dict[str, bytes]:
    """The four figures of a result (``ga_history`` only with a history) as bytes in ``fmt``
    (``FIGURE_FORMATS``), by file name; nothing is written."""
    sc = result.scenario
    limit = sc.controllers.torque_limit
    makers = {
        "ga_history": (lambda: plot_history(result.history)) if result.history else None,
        "joints": lambda: plot_joints(
            result.trajectory,
            np.asarray(sc.goal),
            sc.arm.passive,
            sc.arm.joint_names,
            None if limit is None else np.asarray(limit),
        ),
        "motion": lambda: plot_motion(sc.arm, result.trajectory, sc.obstacles, sc.path_points),
        "psc_timeline": lambda: plot_timeline(
            result.trajectory, sc.n_psc, result.metrics.get("schedule"), psc_labels(sc.controllers)
        ),
    }
    return _render({k: m for k, m in makers.items() if m is not None}, fmt)


def _check_format(fmt: str) -> None:
    if fmt not in FIGURE_FORMATS:  # an UnderactuatedError is a ValueError, as this error was
        raise UnderactuatedError(f"figure format {fmt!r}; allowed: {', '.join(FIGURE_FORMATS)}")


def _render(makers: dict, fmt: str) -> dict[str, bytes]:
    """Each ``makers`` figure as bytes in ``fmt`` (``FIGURE_FORMATS``) by file name
    (``name.fmt``); figures are closed."""
    import io

    _check_format(fmt)

    rendered = {}
    for name, make in makers.items():
        fig = make()
        try:
            buf = io.BytesIO()
            fig.savefig(buf, format=fmt, dpi=110)
        finally:
            plt.close(fig)
        rendered[f"{name}.{fmt}"] = buf.getvalue()
    return rendered


def save_figures(result: RunLike, out: str | Path, fmt: str = "png") -> list[str]:
    """Write the four figures of a result in ``fmt`` (png, pdf, svg) into the folder ``out`` (made,
    with its parents, if missing), each through a temporary file moved into place (a symlink at a
    figure's name is replaced, not followed); return their file names. ``results.save_result``
    uses ``render_figures`` and writes them itself, before ``result.json``."""
    from pathlib import Path

    _check_format(fmt)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UnderactuatedError(f"save_figures: {str(out)!r} exists and is not a directory (the figures' folder)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UnderactuatedError(f"save_figures: cannot create the folder {str(out)!r}: {os_reason(exc)}") from exc
    written = []
    for name, data in render_figures(result, fmt).items():
        atomic_write(out / name, data)
        written.append(name)
    return written


def plot_polish_joints(
    switching: Trajectory,
    polished: Trajectory,
    goal: np.ndarray | None = None,
    passive: Sequence[int] = (),
    names: Sequence[str] | None = None,
) -> Figure:
    """Joint angles (rad), velocities (rad/s) and active torques (N m) of a switching motion
    (thin) and its optimal-control polish (thick) against time."""
    n = polished.q.shape[1]
    names = list(names) if names is not None else [f"q{j + 1}" for j in range(n)]
    fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True, constrained_layout=True)
    for j in range(n):
        style = "--" if j in passive else "-"
        for tr, lw, alpha, tag in ((switching, 0.8, 0.5, " switching"), (polished, 1.8, 1.0, " polished")):
            axes[0].plot(tr.t, tr.q[:, j], style, color=f"C{j}", lw=lw, alpha=alpha, label=names[j] + tag)
            axes[1].plot(tr.t, tr.v[:, j], style, color=f"C{j}", lw=lw, alpha=alpha)
            if j not in passive:
                axes[2].plot(tr.t, tr.tau[:, j], color=f"C{j}", lw=lw, alpha=alpha, label=names[j] + tag)
        if goal is not None:
            axes[0].axhline(goal[j], color=f"C{j}", lw=0.6, ls=":")
    axes[0].set_ylabel("joint angle [rad]")
    axes[1].set_ylabel("joint velocity [rad/s]")
    axes[2].set_ylabel("torque [N m]")
    axes[2].set_title("active joints (thin: switching, thick: polished)", fontsize=8)
    axes[2].set_xlabel("time [s]")
    for ax in (axes[0], axes[2]):
        ax.legend(fontsize=7, ncol=2)
    return fig


def render_polish_figures(result: RunLike, polished: Trajectory, fmt: str = "png") -> dict[str, bytes]:
    """``polish_joints`` and ``polish_motion`` (the polished motion's stroboscopic diagram with
    the switching motion's tip trace) as bytes in ``fmt``, by file name; nothing is written."""
    sc = result.scenario
    sw = result.trajectory

    def motion() -> Figure:
        fig = plot_motion(sc.arm, polished, sc.obstacles, sc.path_points)
        if sc.arm.planar and sw.tip is not None:
            ax = fig.axes[0]
            ax.plot(sw.tip[:, 0], sw.tip[:, 1], color="0.4", lw=0.9, ls="--", label="switching tip")
            ax.legend(fontsize=8)
            ax.set_title("polished motion (dashed: the switching motion's tip)", fontsize=9)
        return fig

    makers = {
        "polish_joints": lambda: plot_polish_joints(
            sw, polished, np.asarray(sc.goal), sc.arm.passive, sc.arm.joint_names
        ),
        "polish_motion": motion,
    }
    return _render(makers, fmt)
