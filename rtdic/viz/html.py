"""The offline replay :func:`write_html_replay`: one self-contained HTML file.

It builds a meshcat animation (:data:`~rtdic.viz.scene.FPS` frames per second of log time) and
writes meshcat's ``static_html``: one file, every asset embedded, that plays in a browser with
no server.
"""

from __future__ import annotations

import os
from pathlib import Path

from rtdic.viz.motion import load_replay
from rtdic.viz.scene import animation, draw_scene
from rtdic.viz.server import _start_server, close_visualizer


def write_html_replay(
    run_dir: str | os.PathLike[str], html_path: str | os.PathLike[str],
    controller: str | None = None, *, loop: bool = False,
) -> Path:
    """Write one self-contained HTML file that replays a run in a browser, offline.

    A meshcat server runs only while the scene is built (meshcat's ``static_html`` comes from
    it) and is stopped before returning.

    Args:
        run_dir: the run folder.
        html_path: the file to write (parent folders are created).
        controller: which controller (default: the first of the run).
        loop: repeat the animation forever; by default it plays once and holds the last
            frame (meshcat's Animations menu plays it again).

    Returns:
        The path written.

    Raises:
        RtdicError: for a missing run folder, an unknown controller or robot files that
            cannot be loaded.
    """
    replay = load_replay(run_dir, controller)
    vis = _start_server()
    try:
        draw_scene(vis, replay)
        vis.set_animation(animation(vis, replay), play=True,
                          repetitions=float("inf") if loop else 1)
        html = vis.static_html()
    finally:
        close_visualizer(vis)
    out = Path(html_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(html, encoding="utf-8")
    return out
