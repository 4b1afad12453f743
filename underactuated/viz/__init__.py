"""Views of arms and motions: meshcat (a live ``Viewer`` on 127.0.0.1, and self-contained HTML)
and the paper's matplotlib figures (``viz.plots``).

``Viewer`` (and ``show`` / ``animate``) draws in a meshcat server bound to the loopback
interface only; ``static_html`` / ``export_html`` / ``html_cell`` give one HTML page that plays
the motion with no server. Layout: ``api`` (this public API), ``scene`` (what is drawn: the
``Drawing``), ``server`` (the meshcat server process), ``recording`` (the static page),
``plots`` (the figures; import ``underactuated.viz.plots`` itself: this package does not, so
that it needs no matplotlib), ``protocol`` (``RunLike``, ``GenerationLike``: what the views
read of a run; they type by these and never import ``results``, which imports them).
"""

from ..exceptions import ViewerError
from ..robot.urdf import ACTIVE_RGBA, LINK_RGBA, PASSIVE_RGBA
from .api import Playback, Viewer, animate, export_html, html_cell, show, static_html
from .protocol import GenerationLike, RunLike
from .scene import MAX_FRAMES, REGULATED_RGBA, check_playback, hex_color

__all__ = [
    "ACTIVE_RGBA",
    "GenerationLike",
    "LINK_RGBA",
    "MAX_FRAMES",
    "PASSIVE_RGBA",
    "REGULATED_RGBA",
    "Playback",
    "RunLike",
    "Viewer",
    "ViewerError",
    "animate",
    "check_playback",
    "export_html",
    "hex_color",
    "html_cell",
    "show",
    "static_html",
]
