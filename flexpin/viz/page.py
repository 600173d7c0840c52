"""The viewer's web page, and a meshcat "window" that records a scene without a server.

:class:`SceneRecorder` stands in for meshcat's ``ViewerWindow``: a
``meshcat.Visualizer(window=SceneRecorder())`` accepts the usual drawing commands
and keeps the resulting scene tree (as meshcat's server does; numbers in single
precision, which halves the animation's size), and
``vis.static_html()`` returns one self-contained HTML file: meshcat's viewer
JavaScript inline, the scene as embedded command blobs, and flexpin's title and
caption. Nothing listens on any port.

The page understands a fragment ``#t=SECONDS``: it pauses the animation at that
time (animation seconds), which is how the browser test takes two screenshots.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import meshcat
import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk

__all__ = ["SceneRecorder", "page_html", "viewer_js_path"]


def viewer_js_path() -> Path:
    """Return meshcat's bundled viewer script (``viewer/dist/main.min.js``)."""
    return Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"


_STYLE = """
body { margin: 0; font-family: sans-serif; }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
#flexpin-caption { position: absolute; left: 8px; top: 8px; max-width: 46vw;
  padding: 6px 9px; background: rgba(255, 255, 255, 0.85); color: #222;
  font-size: 13px; line-height: 1.35; border-radius: 4px; pointer-events: none; }
#flexpin-caption b { font-size: 14px; }
"""

_SEEK = """
(function () {
  var m = /(?:^#|&)t=([0-9.eE+-]+)/.exec(window.location.hash);
  if (m && viewer.animator) {
    viewer.animator.pause();
    viewer.animator.seek(parseFloat(m[1]));
  }
})();
"""

_DECODE = """
function flexpinCommand(b64) {
  var s = atob(b64), a = new Uint8Array(s.length);
  for (var i = 0; i < s.length; i++) { a[i] = s.charCodeAt(i); }
  viewer.handle_command_bytearray(a);
}
"""


def page_html(
    title: str,
    caption: Sequence[str],
    commands: Sequence[bytes] = (),
    *,
    inline_js: bool = True,
    connect: bool = False,
) -> str:
    """The viewer page.

    Args:
        title: Page title (also the caption's first, bold line).
        caption: Further caption lines (plain text; HTML-escaped here).
        commands: msgpack-encoded meshcat commands to replay on load.
        inline_js: Embed meshcat's viewer script (self-contained file) rather than
            load ``main.min.js`` from the server.
        connect: Connect to the serving meshcat websocket (live viewer).
    """
    if inline_js:
        script = "<script>" + viewer_js_path().read_text(encoding="utf-8") + "</script>"
    else:
        script = '<script type="text/javascript" src="main.min.js"></script>'
    lines = [f"<b>{html.escape(title)}</b>"] + [html.escape(x) for x in caption]
    body = "\n".join(f'flexpinCommand("{base64.b64encode(c).decode("ascii")}");' for c in commands)
    live = (
        "try { viewer.connect(); } catch (e) { console.info('no meshcat server:', e); }"
        if connect
        else ""
    )
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>{_STYLE}</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="flexpin-caption">{"<br>".join(lines)}</div>
{script}
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{_DECODE}
{body}
{live}
{_SEEK if commands else ""}
</script>
</body>
</html>
"""


class SceneRecorder:
    """A serverless meshcat window: records the scene tree, writes it as HTML.

    Args:
        title: Page title.
        caption: Caption lines shown over the scene.
    """

    def __init__(self, title: str = "flexpin", caption: Sequence[str] = ()) -> None:
        self.tree = SceneTree()
        self.title = title
        self.caption = list(caption)

    def send(self, command: Any) -> None:
        """Apply one meshcat command (``SetObject``, ``SetTransform``...) to the tree."""
        data = command.lower()
        kind = data["type"]
        path = [p for p in str(data.get("path", "")).split("/") if p]
        packed = umsgpack.packb(data, force_float_precision="single")  # ~0.1 um at 1 m
        if kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                if path[-1] in parent:
                    del parent[path[-1]]
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:  # capture_image and friends need a browser
            raise NotImplementedError(f"meshcat command '{kind}' needs a live viewer")

    def commands(self) -> list[bytes]:
        """The scene as commands: per node object, properties, transform; animations last."""
        out: list[bytes] = []
        animations: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out += list(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                animations.append(node.animation)
        return out + animations

    def get_scene(self) -> str:
        """The self-contained HTML page (what ``Visualizer.static_html()`` returns)."""
        return page_html(self.title, self.caption, self.commands())

    def get_image(self) -> None:
        """Not available without a browser."""
        raise NotImplementedError("a recorded scene has no browser to capture images from")
