"""Meshcat views of arms and motions: a live ``Viewer`` on 127.0.0.1, and self-contained HTML.

``Viewer`` (and ``show`` / ``animate``) draws in a meshcat server bound to the loopback
interface only; ``static_html`` / ``export_html`` / ``html_cell`` give one HTML page that plays
the motion with no server. Layout: ``api`` (this public API), ``scene`` (what is drawn),
``server`` (the meshcat server process), ``recording`` (the static page).
"""

from ..exceptions import ViewerError
from ..robot.urdf import ACTIVE_RGBA, LINK_RGBA, PASSIVE_RGBA
from .api import Playback, Viewer, animate, export_html, html_cell, show, static_html
from .scene import MAX_FRAMES, REGULATED_RGBA, check_playback, hex_color

__all__ = [
    "ACTIVE_RGBA",
    "LINK_RGBA",
    "MAX_FRAMES",
    "PASSIVE_RGBA",
    "REGULATED_RGBA",
    "Playback",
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
