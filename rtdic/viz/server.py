"""meshcat servers and the live replay :func:`serve_replay`.

:func:`serve_replay` starts (or connects to) a meshcat server, prints its URL and plays a run's
motion in real time. Every meshcat server this module starts is stopped before the function
that started it returns (:func:`close_visualizer`).
"""

from __future__ import annotations

import contextlib
import io
import os
import time
from typing import Any

from rtdic.errors import RtdicError
from rtdic.viz.motion import load_replay
from rtdic.viz.scene import _meshcat, animation, draw_scene, show_frame

#: How long to wait for a meshcat server given by its ZMQ address to answer [s].
ZMQ_TIMEOUT_S = 5.0


def _start_server() -> Any:
    """A ``meshcat.Visualizer`` on a new server subprocess (meshcat's banner suppressed)."""
    mc = _meshcat()
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            return mc.Visualizer()
        except RuntimeError as e:
            raise RtdicError(f"cannot start a meshcat server: {e}") from e


def _connect(zmq_url: str) -> Any:
    """A ``meshcat.Visualizer`` on the running server at ``zmq_url``.

    Raises:
        RtdicError: when nothing answers there within :data:`ZMQ_TIMEOUT_S` (meshcat itself
            would wait forever).
    """
    import zmq

    mc = _meshcat()
    probe: Any = zmq.Context.instance().socket(zmq.REQ)
    probe.setsockopt(zmq.LINGER, 0)
    probe.setsockopt(zmq.RCVTIMEO, int(1000 * ZMQ_TIMEOUT_S))
    try:
        probe.connect(zmq_url)
        probe.send(b"url")
        web_url = probe.recv().decode("utf-8")
    except zmq.ZMQError as e:
        raise RtdicError(f"no meshcat server answers at {zmq_url}: {e}") from e
    finally:
        probe.close()
    # meshcat's ViewerWindow(zmq_url) opens a socket it never closes (and prints a banner):
    # build the window on one fresh socket instead
    window = mc.ViewerWindow.__new__(mc.ViewerWindow)
    window.server_proc, window.zmq_url, window.web_url = None, zmq_url, web_url
    window.connect_zmq()
    return mc.Visualizer(window=window)


def _wait_for_browser(vis: Any) -> None:
    """Block until a browser shows the viewer (meshcat's ``wait``), then reconnect.

    The server answers ``wait`` outside its ZMQ event stream, after which it can miss the next
    request (the replay then hangs on its first frame); a fresh connection wakes it up.
    """
    vis.wait()
    vis.window.zmq_socket.close(linger=0)
    vis.window.connect_zmq()


def close_visualizer(vis: Any) -> None:
    """Close the visualizer's socket and stop its server if this process started it.

    Args:
        vis: a ``meshcat.Visualizer``; a server it did not start is left running.
    """
    window = vis.window
    with contextlib.suppress(Exception):
        window.zmq_socket.close(linger=0)
    proc = getattr(window, "server_proc", None)
    if proc is not None:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()
        window.server_proc = None


def serve_replay(
    run_dir: str | os.PathLike[str], controller: str | None = None,
    zmq_url: str | None = None, loops: int = 1, *, wait_for_browser: bool | None = None,
) -> None:
    """Show a run in a meshcat viewer and play it in real time.

    Prints the viewer's URL first. The scene also holds the animation (paused), so a browser
    that connects to a persistent server later can replay it from meshcat's Animations menu.

    Args:
        run_dir: the run folder.
        controller: which controller (default: the first of the run).
        zmq_url: a running meshcat server (``meshcat-server``) to draw in; ``None`` starts a
            server for the duration of the call.
        loops: how many times to play the motion.
        wait_for_browser: play only once a browser shows the viewer (it blocks until then);
            ``None`` waits when this call starts the server, whose URL nobody has opened yet.

    Raises:
        RtdicError: as :func:`~rtdic.viz.html.write_html_replay`, or when no server answers
            at ``zmq_url``.
    """
    if loops < 0:
        raise RtdicError(f"loops must be >= 0, got {loops}")
    replay = load_replay(run_dir, controller)
    vis = _start_server() if zmq_url is None else _connect(zmq_url)
    try:
        print(f"meshcat viewer: {vis.url()}", flush=True)
        draw_scene(vis, replay)
        vis.set_animation(animation(vis, replay), play=False)
        if wait_for_browser or (wait_for_browser is None and zmq_url is None):
            print("open it in a browser: the replay starts when one connects (Ctrl-C stops)",
                  flush=True)
            _wait_for_browser(vis)
        for _ in range(loops):
            start = time.perf_counter()
            for k, t in enumerate(replay.times):
                time.sleep(max(0.0, start + float(t) - time.perf_counter()))
                show_frame(vis, replay, k)
    finally:
        close_visualizer(vis)
