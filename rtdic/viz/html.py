"""The offline replay :func:`write_html_replay`: one self-contained HTML file.

It builds a meshcat animation of every controller of a run (or the ones asked for; one robot
each, overlaid, in the controller's colour, :data:`~rtdic.viz.scene.FPS` frames per second of
log time) and writes meshcat's ``static_html`` — one file, every asset embedded, that plays in
a browser with no server — with an overlay added: a legend of the controllers (a check box
each shows or hides that robot), the reference and the wall, and a clock that shows the
animation's time.
"""

from __future__ import annotations

import html
import json
import os
from collections.abc import Sequence
from pathlib import Path

from rtdic.viz.motion import Replay, load_replays
from rtdic.viz.scene import (
    REFERENCE_COLOR,
    Clone,
    animation,
    draw_scene,
    replay_styles,
    robot_path,
)
from rtdic.viz.server import _start_server, close_visualizer

#: Id of the overlay's root element in the page.
OVERLAY_ID = "rtdic-overlay"
#: Id of the clock's element in the page.
CLOCK_ID = "rtdic-clock"

_OVERLAY_CSS = """
#rtdic-overlay {position: fixed; left: 10px; bottom: 10px; z-index: 10; padding: 8px 10px;
  background: rgba(255, 255, 255, 0.85); border-radius: 4px; color: #222;
  font: 13px/1.45 sans-serif; pointer-events: auto}
#rtdic-overlay .swatch {display: inline-block; width: 22px; height: 0; margin: 0 6px 3px 2px;
  vertical-align: middle; border-top-width: 3px}
#rtdic-clock {font: bold 15px monospace; margin-bottom: 4px}
#rtdic-overlay label {display: block; cursor: pointer}
"""

_OVERLAY_JS = """
(function () {
  // mesh parts shared with the first robot: each source part, when meshcat sets it (the
  // page's commands arrive asynchronously), is cloned to the other robots in their colours
  var clones = %(clones)s, made = 0, bySource = {};
  clones.forEach(function (c) { (bySource[c[0]] = bySource[c[0]] || []).push(c); });
  function parts(path) { return path.split("/").filter(function (x) { return x.length > 0; }); }
  var setObject = viewer.set_object.bind(viewer);
  viewer.set_object = function (path, object) {
    setObject(path, object);
    var key = "/" + path.filter(function (x) { return x !== "<object>"; }).join("/");
    (bySource[key] || []).forEach(function (c) {
      if (!object.isMesh) { return; }
      var copy = object.clone();
      copy.material = object.material.clone();
      copy.material.color.setHex(c[2]);
      copy.material.opacity = c[3];
      copy.material.transparent = c[3] < 1;
      setObject(parts(c[1]), copy);
      made += 1;
      document.getElementById("%(overlay)s").setAttribute("data-shared",
                                                         made + "/" + clones.length);
    });
  };
  var duration = %(duration)s;
  var clock = document.getElementById("%(clock)s");
  function tick() {
    var t = (viewer.animator && viewer.animator.time) || 0;
    clock.textContent = "t = " + t.toFixed(2) + " s / " + duration.toFixed(2) + " s";
  }
  tick();
  setInterval(tick, 50);
  document.querySelectorAll("#%(overlay)s input[data-path]").forEach(function (box) {
    box.addEventListener("change", function () {
      viewer.handle_command({type: "set_property", path: box.dataset.path,
                             property: "visible", value: box.checked});
    });
  });
})();
"""


def write_html_replay(
    run_dir: str | os.PathLike[str], html_path: str | os.PathLike[str],
    controller: str | Sequence[str] | None = None, *, loop: bool = False,
    share_meshes: bool = True,
) -> Path:
    """Write one self-contained HTML file that replays a run in a browser, offline.

    A meshcat server runs only while the scene is built (meshcat's ``static_html`` comes from
    it) and is stopped before returning.

    Args:
        run_dir: the run folder.
        html_path: the file to write (parent folders are created).
        controller: which controller, or which controllers (default: every one of the run).
        loop: repeat the animation forever; by default it plays once and holds the last
            frame (meshcat's Animations menu plays it again).
        share_meshes: embed each mesh once (the other robots' copies are made by the
            page's script, in their colours); ``False`` embeds one copy per robot.

    Returns:
        The path written.

    Raises:
        RtdicError: for a missing run folder, an unknown controller or robot files that
            cannot be loaded.
    """
    names = [controller] if isinstance(controller, str) else controller
    replays = load_replays(run_dir, names)
    vis = _start_server()
    try:
        clones = draw_scene(vis, replays, share_meshes=share_meshes)
        vis.set_animation(animation(vis, replays), play=True,
                          repetitions=float("inf") if loop else 1)
        page = vis.static_html()
    finally:
        close_visualizer(vis)
    out = Path(html_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(with_overlay(page, replays, clones), encoding="utf-8")
    return out


def overlay(replays: Sequence[Replay], clones: Sequence[Clone] = ()) -> str:
    """The HTML of the legend and clock for ``replays`` (style, elements and script).

    ``clones``: mesh parts the script makes from the first robot's (:func:`draw_scene`'s
    ``share_meshes``), each with its own colour: every mesh is embedded in the page once.
    """
    styles = replay_styles(replays)
    rows = []
    for r in replays:
        style = styles[r.controller]
        line = "dashed" if style.linestyle != "-" else "solid"
        rows.append(
            f'<label><input type="checkbox" checked data-path="/meshcat/'
            f'{html.escape(robot_path(r.controller))}"><span class="swatch" style="border-top:'
            f' 3px {line} {style.shade}"></span>{html.escape(style.label)}</label>')
    rows.append(f'<label><span class="swatch" style="border-top: 3px solid {REFERENCE_COLOR}">'
                "</span>reference x_d</label>")
    if any(r.walls for r in replays):
        rows.append('<label><span class="swatch" style="border-top: 8px solid #9e9e9e">'
                    "</span>wall</label>")
    duration = max(float(r.times[-1]) for r in replays)
    script = _OVERLAY_JS % {"duration": json.dumps(duration), "clock": CLOCK_ID,
                            "overlay": OVERLAY_ID, "clones": json.dumps([list(c) for c in clones])}
    return (f"<style>{_OVERLAY_CSS}</style>\n<div id=\"{OVERLAY_ID}\"><div id=\"{CLOCK_ID}\">"
            f"t = 0.00 s</div>{''.join(rows)}</div>\n<script>{script}</script>\n")


def with_overlay(page: str, replays: Sequence[Replay], clones: Sequence[Clone] = ()) -> str:
    """Meshcat's static page with :func:`overlay` added at the end of its body."""
    cut = page.rfind("</body>")
    if cut < 0:
        return page + overlay(replays, clones)
    return page[:cut] + overlay(replays, clones) + page[cut:]
