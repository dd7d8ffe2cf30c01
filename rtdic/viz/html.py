"""The offline replay :func:`write_html_replay`: one self-contained HTML file.

It builds a meshcat animation of every controller of a run (or the ones asked for; one robot
each, in the controller's colour, :data:`~rtdic.viz.scene.FPS` frames per second of log time)
and writes meshcat's ``static_html`` — one file, every asset embedded, that plays in a browser
with no server — with an overlay added: a legend of the controllers (a check box each shows or
hides that robot), the reference and the wall, a clock that shows the animation's time, and
buttons for the layout (overlaid, side by side, ghost) and the camera preset (tool, whole
robot, top, side; :mod:`rtdic.viz.views`). The URL's fragment (or query) chooses them too:
``layout=overlay|side|ghost``, ``solid=<controller>`` (ghost), ``view=tool|robot|top|side``.
"""

from __future__ import annotations

import html
import json
import os
from collections.abc import Sequence
from pathlib import Path

from rtdic.viz.motion import Replay, load_replays
from rtdic.viz.scene import (
    OVERLAY_OPACITY,
    REFERENCE_COLOR,
    Clone,
    animation,
    draw_scene,
    lane_paths,
    replay_styles,
    robot_path,
)
from rtdic.viz.server import _start_server, close_visualizer
from rtdic.viz.views import LAYOUTS, PRESETS, View, page_views

#: Id of the overlay's root element in the page.
OVERLAY_ID = "rtdic-overlay"
#: Id of the clock's element in the page.
CLOCK_ID = "rtdic-clock"
#: Opacity of the robots other than the solid one in the ghost layout.
GHOST_OPACITY = 0.2

_OVERLAY_CSS = """
#rtdic-overlay {position: fixed; left: 10px; top: 10px; z-index: 10; padding: 8px 10px;
  background: rgba(255, 255, 255, 0.85); border-radius: 4px; color: #222;
  font: 13px/1.45 sans-serif; pointer-events: auto}
#rtdic-overlay .swatch {display: inline-block; width: 22px; height: 0; margin: 0 6px 3px 2px;
  vertical-align: middle; border-top-width: 3px}
#rtdic-clock {font: bold 15px monospace; margin-bottom: 4px}
#rtdic-overlay label {display: block; cursor: pointer}
#rtdic-overlay .row {margin-top: 4px; white-space: nowrap}
#rtdic-overlay button {font: 12px sans-serif; padding: 1px 6px; margin-left: 2px;
  border: 1px solid #888; border-radius: 3px; background: #f4f4f4; cursor: pointer}
#rtdic-overlay button.on {background: #333; color: #fff}
#rtdic-overlay select {font: 12px sans-serif}
"""

#: The page's function that places meshcat's camera at ``p`` looking at ``t`` (world, [m]).
_SET_VIEW_JS = """
function rtdicSetView(p, t) {
  // the camera's parent frame is three.js's y-up world: world (x, y, z) = (x, -z, y)
  viewer.camera.position.set(p[0], p[2], -p[1]);
  viewer.controls.target.set(t[0], t[2], -t[1]);
  viewer.controls.update();
  viewer.set_dirty();
}
"""

_OVERLAY_JS = """
(function () {
  var page = %(page)s, root = document.getElementById("%(overlay)s");
  var names = Object.keys(page.lanes);
  var state = {layout: page.layout, view: page.presets[0], solid: names[0]};
  new URLSearchParams(location.search.slice(1) + "&" + location.hash.slice(1))
    .forEach(function (value, key) {
      if (key === "layout" && page.layouts.indexOf(value) >= 0) { state.layout = value; }
      if (key === "view" && page.presets.indexOf(value) >= 0) { state.view = value; }
      if (key === "solid" && names.indexOf(value) >= 0) { state.solid = value; }
    });
  function parts(path) { return path.split("/").filter(function (x) { return x.length > 0; }); }
  function group(path) { return viewer.scene_tree.find(parts(path)).object; }
  function opacity(name) {
    if (state.layout === "side" || names.length < 2) { return 1; }
    if (state.layout === "ghost") { return name === state.solid ? 1 : page.ghost_opacity; }
    return page.overlay_opacity;
  }
  function restyle(name, object) {  // a robot's meshes, in the layout's opacity
    var o = opacity(name), ghost = state.layout === "ghost" && name !== state.solid;
    object.traverse(function (m) {
      if (!m.isMesh || !m.material) { return; }
      m.material.opacity = o;
      m.material.transparent = o < 1;
      m.material.depthWrite = !ghost;
      m.material.needsUpdate = true;
    });
  }
  function arrived(key, object) {  // style what meshcat sets: robot meshes and path lines
    var p = parts(key), name = p[2] === "robots" ? p[3] : null;
    if (p[1] !== "rtdic") { return; }
    if (name !== null && p[4] === "visuals") { restyle(name, object); }
    if (object.isLine) { object.material.depthTest = false; object.renderOrder = 10; }
  }
  // mesh parts shared with the first robot: each source part, when meshcat sets it (the
  // page's commands arrive asynchronously), is cloned to the other robots in their colours
  var clones = %(clones)s, made = 0, bySource = {};
  clones.forEach(function (c) { (bySource[c[0]] = bySource[c[0]] || []).push(c); });
  var setObject = viewer.set_object.bind(viewer);
  viewer.set_object = function (path, object) {
    setObject(path, object);
    var key = "/" + path.filter(function (x) { return x !== "<object>"; }).join("/");
    arrived(key, object);
    (bySource[key] || []).forEach(function (c) {
      if (!object.isMesh) { return; }
      var copy = object.clone();
      copy.material = object.material.clone();
      copy.material.color.setHex(c[2]);
      copy.material.opacity = c[3];
      copy.material.transparent = c[3] < 1;
      setObject(parts(c[1]), copy);
      arrived(c[1], copy);
      made += 1;
      root.setAttribute("data-shared", made + "/" + clones.length);
    });
  };
  %(set_view)s
  function show() {  // the layout: lane offsets, environment copies, opacities, camera
    names.forEach(function (name) {
      var off = state.layout === "side" ? page.offsets[name] : [0, 0, 0];
      page.lanes[name].forEach(function (path, i) {
        var g = group(path);
        g.position.set(off[0], off[1], off[2]);
        if (i > 0) { g.visible = state.layout === "side" || name === page.primary; }
      });
      restyle(name, group(page.lanes[name][0] + "/visuals"));
    });
    var v = page.views[state.layout === "side" ? "side" : "overlay"][state.view];
    rtdicSetView(v.position, v.target);
    root.querySelectorAll("button").forEach(function (b) {
      b.classList.toggle("on", b.dataset.layout === state.layout ||
                               b.dataset.view === state.view);
    });
    var solid = document.getElementById("rtdic-solid");
    if (solid) { solid.value = state.solid; solid.disabled = state.layout !== "ghost"; }
    root.setAttribute("data-layout", state.layout);
    root.setAttribute("data-view", state.view);
  }
  function remember() {
    var hash = "layout=" + state.layout + "&view=" + state.view;
    if (state.layout === "ghost") { hash += "&solid=" + encodeURIComponent(state.solid); }
    history.replaceState(null, "", "#" + hash);
  }
  root.querySelectorAll("button").forEach(function (b) {
    b.addEventListener("click", function () {
      state.layout = b.dataset.layout || state.layout;
      state.view = b.dataset.view || state.view;
      show();
      remember();
    });
  });
  var solid = document.getElementById("rtdic-solid");
  if (solid) {
    solid.addEventListener("change", function () {
      state.solid = solid.value;
      show();
      remember();
    });
  }
  show();
  var duration = %(duration)s;
  var clock = document.getElementById("%(clock)s");
  function tick() {
    var t = (viewer.animator && viewer.animator.time) || 0;
    clock.textContent = "t = " + t.toFixed(2) + " s / " + duration.toFixed(2) + " s";
  }
  tick();
  setInterval(tick, 50);
  root.querySelectorAll("input[data-path]").forEach(function (box) {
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
    it) and is stopped before returning. The page opens side by side when it replays several
    controllers (overlaid otherwise); its URL can ask for a layout and a camera preset, e.g.
    ``replay.html#layout=ghost&solid=tdic&view=top`` (:mod:`rtdic.viz.views`).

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
        clones = draw_scene(vis, replays, share_meshes=share_meshes, page=True)
        vis.set_animation(animation(vis, replays), play=True,
                          repetitions=float("inf") if loop else 1)
        page = vis.static_html()
    finally:
        close_visualizer(vis)
    out = Path(html_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(with_overlay(page, replays, clones), encoding="utf-8")
    return out


def default_layout(replays: Sequence[Replay]) -> str:
    """The layout the page opens in: side by side for several controllers, else overlaid."""
    return "side" if len(replays) > 1 else "overlay"


def _buttons(kind: str, labels: dict[str, str]) -> str:
    return "".join(f'<button type="button" data-{kind}="{k}">{html.escape(v)}</button>'
                   for k, v in labels.items())


def overlay(replays: Sequence[Replay], clones: Sequence[Clone] = ()) -> str:
    """The HTML of the legend, clock and controls for ``replays`` (style, elements and script).

    The controls choose the layout (overlaid, side by side or ghost, with the ghost's solid
    robot) and the camera preset (:mod:`rtdic.viz.views`).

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
    if len(replays) > 1:
        options = "".join(f'<option value="{html.escape(r.controller)}">'
                          f"{html.escape(r.controller)}</option>" for r in replays)
        rows.append('<div class="row">layout ' + _buttons("layout", {
            "overlay": "overlaid", "side": "side by side", "ghost": "ghost"})
            + f' <select id="rtdic-solid" title="the ghost layout\'s solid robot">{options}'
            "</select></div>")
    rows.append('<div class="row">camera ' + _buttons("view", {
        "tool": "tool", "robot": "whole robot", "top": "top", "side": "side"}) + "</div>")
    views = page_views(replays)
    data = {**views.as_json(), "lanes": {r.controller: [f"/meshcat/{p}" for p in
                                                        lane_paths(r.controller)]
                                         for r in replays},
            "layout": default_layout(replays), "layouts": list(LAYOUTS),
            "presets": list(PRESETS), "overlay_opacity": OVERLAY_OPACITY,
            "ghost_opacity": GHOST_OPACITY}
    duration = max(float(r.times[-1]) for r in replays)
    script = _OVERLAY_JS % {"duration": json.dumps(duration), "clock": CLOCK_ID,
                            "overlay": OVERLAY_ID, "clones": json.dumps([list(c) for c in clones]),
                            "page": json.dumps(data), "set_view": _SET_VIEW_JS}
    return (f"<style>{_OVERLAY_CSS}</style>\n<div id=\"{OVERLAY_ID}\"><div id=\"{CLOCK_ID}\">"
            f"t = 0.00 s</div>{''.join(rows)}</div>\n<script>{script}</script>\n")


def _at_end(page: str, extra: str) -> str:
    """``page`` with ``extra`` added at the end of its body."""
    cut = page.rfind("</body>")
    return page + extra if cut < 0 else page[:cut] + extra + page[cut:]


def with_overlay(page: str, replays: Sequence[Replay], clones: Sequence[Clone] = ()) -> str:
    """Meshcat's static page with :func:`overlay` added at the end of its body."""
    return _at_end(page, overlay(replays, clones))


def with_view(page: str, view: View) -> str:
    """Meshcat's static page with its camera at a preset (as the replay's script places it).

    Args:
        page: a meshcat ``static_html`` page.
        view: the camera preset (:func:`~rtdic.viz.views.page_views`).

    Returns:
        The page, with a script that places the camera.
    """
    call = f"rtdicSetView({json.dumps(view.position.tolist())}, {json.dumps(view.target.tolist())})"
    return _at_end(page, f"<script>{_SET_VIEW_JS}{call};</script>\n")
