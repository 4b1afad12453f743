"""The static recording window and the self-contained HTML page it writes.

``RecordingWindow`` stands in for a meshcat server: a ``meshcat.Visualizer`` given it keeps
the scene tree in-process, and ``get_scene`` (hence ``Visualizer.static_html()``) returns one
HTML page with meshcat's JavaScript and every scene command inlined, plus a caption naming the
active partly stable controller as the animation plays. The page needs no server and no network.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import Any

from ..exceptions import ViewerError

HTML_TEMPLATE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#ua-caption {{ position: absolute; left: 8px; bottom: 8px; font: 14px/1.35 sans-serif; color: #111;
  background: rgba(255, 255, 255, 0.75); padding: 4px 8px; border-radius: 4px; pointer-events: none;
  white-space: pre; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="ua-caption"></div>
<script>
{js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = {commands};
  for (var k = 0; k < commands.length; k++) {{
    var bin = atob(commands[k]);
    var bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }}
}})();
(function () {{
  var caption = {caption};
  var box = document.getElementById("ua-caption");
  var head = caption.title || "";
  var labels = caption.labels || [];   // [[play time s, text], ...] sorted by time
  var speed = caption.speed || 1.0;
  function tick() {{
    var t = (viewer.animator && viewer.animator.time) || 0.0;
    var text = "";
    for (var i = 0; i < labels.length; i++) {{ if (labels[i][0] <= t + 1e-9) text = labels[i][1]; }}
    var line = labels.length ? "t = " + (t * speed).toFixed(2) + " s   " + text : "";
    box.textContent = head + (head && line ? "\\n" : "") + line;
    box.style.display = box.textContent ? "block" : "none";
    requestAnimationFrame(tick);
  }}
  tick();
}})();
</script>
</body>
</html>
"""


def page_html(title: str, commands: list[bytes], caption: dict[str, Any] | None = None) -> str:
    """One self-contained HTML page that replays meshcat ``commands`` with meshcat's JS inlined.

    Args:
        title: page title (escaped here).
        commands: msgpack-encoded meshcat commands, in the order they are to run.
        caption: ``{"title": str, "labels": [[play time s, text], ...], "speed": float}`` for
            the overlay text; None or ``{}`` for none.
    """
    from meshcat.servers.zmqserver import VIEWER_ROOT

    js = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
    if "</script" in js.lower():  # pragma: no cover - would end the inline script early
        raise ViewerError("meshcat's main.min.js contains '</script' and cannot be inlined")
    cmds = json.dumps([base64.b64encode(c).decode("ascii") for c in commands])
    return HTML_TEMPLATE.format(title=html.escape(title), js=js, commands=cmds, caption=json.dumps(caption or {}))


class RecordingWindow:
    """An in-process meshcat window: keeps the scene tree as the server does, writes static HTML.

    The animation is emitted after every object (meshcat's server emits it first, before the
    objects it targets exist), and commands run synchronously in order rather than through
    ``fetch`` promises.

    Args:
        title: page title.
        caption: overlay text (see ``page_html``); may be set later.
    """

    web_url = "(static HTML: no server)"

    def __init__(self, title: str = "underactuated", caption: dict[str, Any] | None = None):
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.animation: bytes | None = None
        self.title, self.caption = title, caption

    def send(self, command) -> None:
        """Apply one meshcat command to the recorded scene tree."""
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        if kind == "set_animation":
            self.animation = packed
            return
        if kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        else:  # pragma: no cover - meshcat has no other scene commands
            raise ViewerError(f"unsupported meshcat command {kind!r}")

    def commands(self) -> list[bytes]:
        """The packed commands that rebuild the scene: objects, properties, transforms, then
        the animation."""
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def get_scene(self) -> str:
        """The recorded scene as one self-contained HTML page."""
        return page_html(self.title, self.commands(), self.caption)

    def get_image(self):
        raise ViewerError("a static HTML scene has no browser to capture from")

    def close(self) -> None:
        """Nothing to close: a recording holds no server or socket."""
