"""The public viewing API: a live ``Viewer`` on 127.0.0.1, and self-contained HTML pages.

Two ways to look at a motion:

- ``Viewer``: starts a meshcat server as a child process bound to 127.0.0.1 only (web page and
  ZeroMQ socket), loads an arm through Pinocchio's ``MeshcatVisualizer``, and shows a
  configuration (``show``) or plays a ``Trajectory`` / ``Result`` (``animate``). Playback is a
  meshcat ``Animation`` run by the browser, at real time or scaled by ``speed``, so ``animate``
  returns at once; ``stream=True`` instead sends the poses from Python in a background thread.
  ``viewer.jupyter_cell()`` embeds the page in a notebook. ``close()`` (or ``with Viewer() as
  v:``) stops the server; so do garbage collection and interpreter exit, and the server also
  exits by itself when the process that started it dies.
- ``export_html`` / ``static_html``: the same scene and animation as one HTML file that opens in
  any browser with no server (meshcat's ``static_html()`` of a ``Visualizer`` whose commands are
  recorded in-process, the meshcat JavaScript inlined). ``html_cell`` shows it in a notebook.

Nothing here blocks except ``Viewer.wait``.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
import weakref
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..exceptions import ViewerError
from ..rundir import atomic_write, check_not_run_file
from .recording import RecordingWindow
from .scene import NO_PSC, Drawing, DrawingContent
from .server import ServerWindow, require_meshcat, start_server, stop_server

if TYPE_CHECKING:
    from ..robot.model import Arm
    from ..scenario import Scenario
    from ..sim.controllers import PSCFamily
    from ..sim.simulate import Trajectory
    from .protocol import RunLike


# ------------------------------------------------------------------------------ what to draw
def _is_result(source: Any) -> bool:
    """Whether ``source`` is a run (duck-typed as a ``protocol.RunLike``: the views never import ``results``)."""
    return all(hasattr(source, a) for a in ("scenario", "seed", "genes", "metrics", "trajectory"))


def _resolve(
    source: RunLike | Trajectory | None,
    arm: Arm | None,
    scenario: Scenario | None,
    controllers: PSCFamily | None = None,
) -> tuple[DrawingContent, Trajectory | None]:
    """Resolve what to draw into the drawing content and a trajectory (None for a still view).

    Args:
        source: a ``Result``, a ``Trajectory`` or None.
        arm: the arm, when there is no scenario (a ``Result`` knows its scenario).
        scenario: obstacles, path and PSCs to draw.
        controllers: the PSC family the labels name.

    Raises:
        ViewerError: the pieces are missing or do not fit together (joint counts, PSC indices).
    """
    from ..sim.simulate import BatchTrajectory, Trajectory

    title = ""
    trajectory = None
    if _is_result(source):
        result: Any = source
        scenario = scenario or result.scenario
        trajectory = result.trajectory
        m = result.metrics
        bits = [f"{result.scenario.name} (seed {result.seed})"]
        if m.get("final_error") is not None:
            bits.append(f"final error {m['final_error']:.3g} rad")
        if m.get("min_clearance") is not None:
            bits.append(f"min clearance {m['min_clearance']:.3g} m")
        if m.get("max_path_deviation") is not None:
            bits.append(f"max path deviation {m['max_path_deviation']:.3g} m")
        title = ", ".join(bits)
    elif isinstance(source, BatchTrajectory):
        raise ViewerError("a BatchTrajectory holds a population: pick one rollout, e.g. batch[0]")
    elif isinstance(source, Trajectory):
        trajectory = source
    elif source is not None:
        raise ViewerError(f"cannot draw a {type(source).__name__}: give a Result or a Trajectory")
    if scenario is not None:
        if arm is not None and arm is not scenario.arm and arm.n != scenario.arm.n:
            raise ViewerError(f"arm has {arm.n} joints but the scenario's arm has {scenario.arm.n}")
        arm = arm or scenario.arm
        title = title or scenario.name
        content = DrawingContent(
            arm, tuple(scenario.obstacles), scenario.path_points, scenario.controllers, title, scenario
        )
    elif arm is not None:
        content = DrawingContent(arm, title=title or arm.name)
    else:
        raise ViewerError("a Trajectory does not know its arm: pass arm=... or scenario=...")
    if controllers is not None:
        if controllers.arm.n != content.arm.n:
            raise ViewerError(f"the controllers are for {controllers.arm.n} joints, the arm has {content.arm.n}")
        content = dataclasses.replace(content, controllers=controllers)
    if trajectory is not None and trajectory.q.shape[1] != content.arm.n:
        raise ViewerError(f"the trajectory has {trajectory.q.shape[1]} joints but the arm has {content.arm.n}")
    if trajectory is not None:
        n_psc = len(content.family())
        if trajectory.active.size and (trajectory.active.min() < NO_PSC or trajectory.active.max() >= n_psc):
            raise ViewerError(
                f"the trajectory's active PSC indices must be in {NO_PSC}..{n_psc - 1} (the arm's "
                f"{n_psc} PSCs; {NO_PSC}: none in force, as in a polished motion)"
            )
    return content, trajectory


# ------------------------------------------------------------------------------ live viewer
class Playback:
    """A streamed animation running in a background thread (``Viewer.animate(stream=True)``).

    Args:
        target: the streaming loop; it returns early once the event it is given is set.
    """

    def __init__(self, target: Callable[[threading.Event], None]):
        self._stop = threading.Event()
        self.error: BaseException | None = None

        def run() -> None:
            try:
                target(self._stop)
            except BaseException as exc:  # reported by wait()
                self.error = exc

        self._thread = threading.Thread(target=run, name="underactuated-playback", daemon=True)
        self._thread.start()

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def stop(self, timeout: float | None = None) -> None:
        """Stop streaming; returns when the thread has ended (or after ``timeout`` s)."""
        self._stop.set()
        self._thread.join(timeout)

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for the end of the playback; True if it ended. Re-raises a streaming error."""
        self._thread.join(timeout)
        if self.error is not None:
            raise self.error
        return not self._thread.is_alive()


class Viewer:
    """A meshcat viewer on 127.0.0.1: ``show`` a configuration, ``animate`` a motion.

    Starting one launches a meshcat server process (web page and ZeroMQ socket on the loopback
    interface only, first free ports from 7000 and 6000). Open ``viewer.url`` in a browser, or
    call ``viewer.jupyter_cell()`` as the last line of a notebook cell. Nothing blocks; a
    server that stops answering raises ``ViewerError`` after ``timeout`` seconds.

    >>> with Viewer() as viewer:               # doctest: +SKIP
    ...     viewer.show(arm, q)
    ...     viewer.animate(result, speed=0.5)  # the browser plays it at half speed

    Args:
        timeout: seconds to wait for the server to start and for each reply.
        open: also open the page in the system's web browser.
    """

    def __init__(self, *, timeout: float = 30.0, open: bool = False):
        mc = require_meshcat()
        if not (math.isfinite(timeout) and timeout > 0):
            raise ViewerError(f"timeout = {timeout}: must be a finite number of seconds > 0")
        self._proc, zmq_url, web_url, self._log = start_server(timeout)
        try:
            self._window = ServerWindow(zmq_url, web_url, timeout)
        except BaseException:
            stop_server(self._proc, self._log)
            raise
        # runs on close(), on garbage collection and at interpreter exit
        self._finalizer = weakref.finalize(self, stop_server, self._proc, self._log, self._window)
        self.vis = mc.Visualizer(window=self._window)
        self._drawing: Drawing | None = None
        self._playback: Playback | None = None
        if open:
            import webbrowser

            webbrowser.open(self.url, new=2)

    # -------------------------------------------------------------------------- info
    @property
    def url(self) -> str:
        """The viewer's web page, ``http://127.0.0.1:PORT/static/``."""
        return self._window.web_url

    @property
    def zmq_url(self) -> str:
        """The server's ZeroMQ address, ``tcp://127.0.0.1:PORT``."""
        return self._window.zmq_url

    @property
    def pid(self) -> int:
        """Process id of the meshcat server."""
        return self._proc.pid

    @property
    def closed(self) -> bool:
        return not self._finalizer.alive

    def __repr__(self) -> str:
        return f"<Viewer {'closed' if self.closed else self.url}>"

    def _check(self) -> None:
        if self.closed:
            raise ViewerError("the viewer is closed")
        if self._proc.poll() is not None:
            raise ViewerError(f"the meshcat server exited (code {self._proc.returncode})")

    def wait(self, timeout: float | None = None, poll: float = 0.5) -> bool:
        """Block until the meshcat server process exits; True if it has.

        Args:
            timeout: give up after this many seconds (None: wait for ever, e.g. until Ctrl-C).
            poll: seconds between checks.
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        while self._proc.poll() is None:
            left = poll if deadline is None else min(poll, deadline - time.monotonic())
            if left <= 0:
                return False
            time.sleep(left)
        return True

    # -------------------------------------------------------------------------- drawing
    def _stop_playback(self) -> None:
        if self._playback is not None:
            self._playback.stop()
            self._playback = None

    def load(
        self, arm: Arm | None = None, *, scenario: Scenario | None = None, trajectory: Trajectory | None = None
    ) -> Viewer:
        """Draw ``arm`` (or the scenario's arm, obstacles and path) afresh; return self."""
        self._check()
        self._stop_playback()
        content, _ = _resolve(None, arm, scenario)
        self.vis.set_animation(require_meshcat().animation.Animation(), play=False)  # drop any old clip
        self._drawing = Drawing(self.vis, content, trajectory)
        return self

    def show(
        self,
        arm_or_q: Arm | Sequence[float] | np.ndarray,
        q: Sequence[float] | np.ndarray | None = None,
        *,
        scenario: Scenario | None = None,
    ) -> Viewer:
        """Show a configuration: ``show(arm, q)``, or ``show(q)`` for the arm loaded last.

        Args:
            arm_or_q: an ``Arm`` (then ``q`` is required), or q itself.
            q: joint positions ``(n,)``, rad.
            scenario: also draw its obstacles and path (its arm is used when none is given).
        """
        from ..robot.model import Arm

        self._check()
        self._stop_playback()
        arm = arm_or_q if isinstance(arm_or_q, Arm) else None
        if arm is None:
            q = arm_or_q  # type: ignore[assignment]
        if q is None:
            raise ViewerError("show(arm, q): the configuration q is missing")
        if arm is None and scenario is None and self._drawing is None:
            raise ViewerError("no arm loaded yet: call show(arm, q)")
        if (
            self._drawing is None
            or (arm is not None and self._drawing.arm is not arm)
            or (scenario is not None and self._drawing.content.scenario is not scenario)
        ):
            self.load(arm, scenario=scenario)
        drawing = self._drawing
        assert drawing is not None
        qa = np.asarray(q, dtype=float)
        if qa.shape != (drawing.arm.n,) or not np.all(np.isfinite(qa)):
            raise ViewerError(f"q must be {drawing.arm.n} finite joint positions (rad), got {np.asarray(q).tolist()}")
        self.vis.set_animation(require_meshcat().animation.Animation(), play=False)
        drawing.place(qa)
        drawing.show_psc(None)
        return self

    def animate(
        self,
        source: RunLike | Trajectory,
        speed: float = 1.0,
        *,
        arm: Arm | None = None,
        scenario: Scenario | None = None,
        controllers: PSCFamily | None = None,
        fps: float = 30.0,
        loop: bool = False,
        stream: bool = False,
    ) -> Playback | None:
        """Play a ``Result`` or a ``Trajectory`` (with ``arm=`` or ``scenario=``).

        By default the motion is sent once as a meshcat animation that the browser plays at
        ``speed`` times real time (with play/pause and a time slider under "Animations"); the
        call returns at once and gives None. ``stream=True`` sends each frame's poses from
        Python at ``fps`` in a background thread instead and returns its ``Playback``
        (``wait()``, ``stop()``); a page opened later then shows only the current pose.

        Args:
            source: the result or trajectory.
            speed: playback speed, 1 = real time, 0.5 = half speed.
            arm, scenario: what the trajectory belongs to (a ``Result`` knows its scenario).
            controllers: the PSC family the labels name (default: the scenario's, or the arm's
                default family: the regulated sets do not depend on the gains).
            fps: frames per second of playback.
            loop: repeat the animation (browser playback) until another one is sent.
            stream: stream from Python instead of browser playback.
        """
        self._check()
        self._stop_playback()
        content, tr = _resolve(source, arm, scenario, controllers)
        if tr is None:
            raise ViewerError("animate needs a Result or a Trajectory; use show(arm, q) for a still pose")
        drawing = Drawing(self.vis, content, tr)
        self._drawing = drawing
        play, idx = drawing.frames(tr, speed, fps)
        drawing.place(tr.q[idx[0]])
        if not stream:
            drawing.show_psc(None)
            anim = drawing.animation(tr, speed, fps)
            self.vis.set_animation(anim, play=True, repetitions=10**9 if loop else 1)
            return None
        self.vis.set_animation(require_meshcat().animation.Animation(), play=False)
        switches = drawing.switches(tr, speed)

        def run(stop: threading.Event) -> None:
            start = time.monotonic()
            current = None
            for f, i in enumerate(idx):
                delay = start + play[f] - time.monotonic()
                if delay > 0 and stop.wait(delay):
                    return
                if stop.is_set() or self.closed:
                    return
                psc = [k for tp, k in switches if tp <= play[f] + 1e-9][-1]
                if psc != current:
                    drawing.show_psc(psc)
                    current = psc
                drawing.place(tr.q[i])

        self._playback = Playback(run)
        return self._playback

    # -------------------------------------------------------------------------- output
    def jupyter_cell(self, height: int = 400):
        """An IPython ``HTML`` iframe of the live viewer (the last expression of a cell)."""
        self._check()
        return self.vis.jupyter_cell(height=height)

    def static_html(self) -> str:
        """The server's current scene as meshcat's static HTML (no animation ordering fix;
        prefer the module's ``export_html`` for a motion)."""
        self._check()
        return self.vis.static_html()

    def close(self) -> None:
        """Stop any streaming, disconnect and stop the server (idempotent)."""
        if self._playback is not None:
            self._playback.stop(timeout=5)
            self._playback = None
        self._finalizer()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ------------------------------------------------------------------------------ functions
def show(
    arm: Arm, q: Sequence[float] | np.ndarray, *, viewer: Viewer | None = None, scenario: Scenario | None = None
) -> Viewer:
    """Show ``arm`` at ``q (n,)``, rad, in ``viewer`` (a new ``Viewer`` if None; close it when done)."""
    viewer = viewer or Viewer()
    return viewer.show(arm, q, scenario=scenario)


def animate(source: RunLike | Trajectory, speed: float = 1.0, *, viewer: Viewer | None = None, **kwargs: Any) -> Viewer:
    """Play ``source`` in ``viewer`` (a new ``Viewer`` if None); see ``Viewer.animate``."""
    viewer = viewer or Viewer()
    viewer.animate(source, speed, **kwargs)
    return viewer


def static_html(
    source: RunLike | Trajectory | None = None,
    scenario: Scenario | None = None,
    *,
    arm: Arm | None = None,
    controllers: PSCFamily | None = None,
    q: Sequence[float] | np.ndarray | None = None,
    speed: float = 1.0,
    fps: float = 30.0,
    loop: bool = False,
    title: str | None = None,
) -> str:
    """The text of a self-contained HTML page that plays ``source`` (or shows ``arm`` at ``q``).

    Args:
        source: a ``Result`` or a ``Trajectory`` (then ``scenario=`` or ``arm=``); None to show
            a still configuration ``q``.
        scenario: obstacles, path and PSCs to draw (a ``Result`` brings its own).
        arm: the arm, when there is no scenario.
        controllers: the PSC family the labels name (as in ``Viewer.animate``).
        q: configuration ``(n,)``, rad, for a still page (default: the trajectory's first
            sample, or zeros).
        speed, fps, loop: playback as in ``Viewer.animate``.
        title: page title and caption (default: the scenario's name and the result's metrics).
    """
    mc = require_meshcat()
    content, tr = _resolve(source, arm, scenario, controllers)
    if title is not None:
        content = dataclasses.replace(content, title=title)
    window = RecordingWindow(title=content.title or "underactuated")
    vis = mc.Visualizer(window=window)
    drawing = Drawing(vis, content, tr)
    if tr is not None:
        _, idx = drawing.frames(tr, speed, fps)
        drawing.place(tr.q[idx[0]] if q is None else np.asarray(q, dtype=float))
        vis.set_animation(drawing.animation(tr, speed, fps), play=True, repetitions=10**9 if loop else 1)
    else:
        qa = np.zeros(content.arm.n) if q is None else np.asarray(q, dtype=float)
        if qa.shape != (content.arm.n,):
            raise ViewerError(f"q must have {content.arm.n} entries, got {qa.shape}")
        drawing.place(qa)
    window.caption = drawing.caption(tr, speed)
    return vis.static_html()


def export_html(
    source: RunLike | Trajectory | None,
    path: str | Path,
    scenario: Scenario | None = None,
    **kwargs: Any,
) -> Path:
    """Write ``static_html(source, scenario, **kwargs)`` to ``path`` (folders are created).

    The file inlines meshcat's JavaScript (about 1 MB) and the animation; it needs no server
    and no network. It is written through a temporary file moved into place (a symlink at
    ``path`` is replaced, not followed); a ``path`` that is a run's or a polished directory's own
    file (``rundir.check_not_run_file``: result.json, polish.json, trajectory.npz, ...) is refused.
    Returns the path.
    """
    out = check_not_run_file(path, "HTML file")  # never a run's or a polish's own file (result.json, ...)
    text = static_html(source, scenario, **kwargs)
    out.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(out, text.encode("utf-8"))


def html_cell(
    source: RunLike | Trajectory | None, scenario: Scenario | None = None, *, height: int = 400, **kwargs: Any
):
    """An IPython ``HTML`` iframe holding ``static_html(...)``: works with no server, e.g.
    with a remote kernel or in a notebook saved with its outputs."""
    from IPython.display import HTML

    doc = static_html(source, scenario, **kwargs).replace("&", "&amp;").replace('"', "&quot;")
    return HTML(
        f'<div style="height: {int(height)}px; width: 100%; resize: both; overflow: hidden">'
        f'<iframe srcdoc="{doc}" style="width: 100%; height: 100%; border: none"></iframe></div>'
    )
