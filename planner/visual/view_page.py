"""The viewer page: one self-contained HTML file, plotly.js embedded, no network.

The only module that touches plotly: it embeds the plotly.js bundle that the ``plotly``
package ships (``plotly.offline.get_plotlyjs``), gzip-compressed and base64-encoded (a
third of its 4.8 MB; the browser inflates it with its built-in ``DecompressionStream``
and runs it as a script), and the clips' data as JSON. The page's own script,
``view_page.js`` beside this module, is the glue: a 3-D scene (body, legs, feet, ground
grid, foot traces, support polygon; free camera, equal axes), joint-angle and joint-speed
charts with their limits and a cursor, play and pause, a time slider, playback speed, a
clip selector and the frame's figures. Errors the page meets are listed in it
(``#errors``) and kept in ``window.viewerErrors``; ``window.viewer.ready`` turns true once
it has drawn.

A *live* page (written by ``view --watch``) carries its stamp, a hash of its data, and
twice a second loads :data:`STAMP_FILE` beside it (a ``<script>`` element, which a page
opened from a file may load, unlike ``fetch``). That script calls ``hexaplanLive`` with
the stamp of the page now on disk; when it differs the page keeps its clip, frame, camera
and playing state in ``sessionStorage`` and reloads itself, and the new page restores them.
"""

from __future__ import annotations

import base64
import functools
import gzip
import hashlib
import json
from importlib import resources
from typing import Any

__all__ = ["view_html", "live_stamp", "stamp_script", "STAMP_FILE"]

#: The file beside a live page that names the page on disk.
STAMP_FILE = "view.stamp.js"

_STYLE = """
body { font-family: sans-serif; margin: 8px; }
#bar { display: flex; gap: 10px; align-items: center; flex-wrap: wrap; }
#frame { width: 480px; }
#main { display: flex; gap: 8px; }
#scene { width: 640px; height: 560px; }
#charts { display: flex; flex-direction: column; }
.chart { width: 620px; height: 275px; }
#figures { font-family: monospace; white-space: pre; margin: 6px 0; }
#errors { color: #b00; font-family: monospace; white-space: pre; }
"""

@functools.cache
def _packed_plotly() -> str:
    """plotly.js, gzip-compressed (fixed mtime: the same bytes every run) and base64."""
    from plotly.offline import get_plotlyjs

    return base64.b64encode(gzip.compress(get_plotlyjs().encode(), 9, mtime=0)).decode()


def _script() -> str:
    """The page's own script (``view_page.js`` beside this module)."""
    return (resources.files("planner.visual") / "view_page.js").read_text(encoding="utf-8")


def _payload(data: dict[str, Any]) -> str:
    return json.dumps(data, separators=(",", ":")).replace("</", "<\\/")


def live_stamp(data: dict[str, Any]) -> str:
    """The stamp of the page for ``data``: the first 16 hex digits of its data's SHA-256."""
    return hashlib.sha256(_payload(data).encode()).hexdigest()[:16]


def stamp_script(stamp: str) -> str:
    """The content of :data:`STAMP_FILE` for a page of ``stamp``."""
    return f'hexaplanLive("{stamp}");\n'


def view_html(data: dict[str, Any], live: bool = False) -> str:
    """The page for ``data`` (see :func:`planner.visual.view_data.view_data`).

    ``live``: the page reloads itself when :data:`STAMP_FILE` names another page.
    """
    packed = _packed_plotly()
    payload = _payload(data)
    stamp = json.dumps(live_stamp(data) if live else None)
    title = str(data["title"]).replace("<", "&lt;")
    return "\n".join([
        "<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
        f"<title>hexaplan viewer: {title}</title>", f"<style>{_STYLE}</style>",
        "</head>", "<body>",
        f"<h3>{title}</h3>",
        '<div id="bar"><select id="clip"></select><button id="play">play</button>',
        '<input id="frame" type="range" min="0" max="0" value="0" step="1">',
        'speed <select id="speed"><option value="0.25">0.25x</option>'
        '<option value="0.5">0.5x</option><option value="1" selected>1x</option>'
        '<option value="2">2x</option></select></div>',
        '<div id="figures"></div><div id="errors"></div>',
        '<div id="main"><div id="scene"></div><div id="charts">'
        '<div id="angles" class="chart"></div><div id="speeds" class="chart"></div></div></div>',
        f'<script type="application/json" id="view-data">{payload}</script>',
        f'<script type="application/json" id="live-stamp">{stamp}</script>',
        f'<script type="application/octet-stream" id="plotly-gz">{packed}</script>',
        f"<script>{_script()}</script>", "</body>", "</html>", ""])
