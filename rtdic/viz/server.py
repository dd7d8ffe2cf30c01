"""meshcat servers and the live replay :func:`serve_replay`.

:func:`serve_replay` starts (or connects to) a meshcat server, prints its URL and plays a run's
motion in real time, every controller at once (one robot each, as in the HTML replay), over and
over until Ctrl-C by default. Every meshcat server this module starts is stopped before the
function that started it returns (:func:`close_visualizer`).
"""

from __future__ import annotations

import contextlib
import io
import os
import time
from collections.abc import Sequence
from typing import Any

from rtdic.errors import RtdicError
from rtdic.viz.motion import load_replays
from rtdic.viz.scene import _meshcat, animation, draw_scene, show_frame

#: How long to wait for a meshcat server given by its ZMQ address to answer [s].
ZMQ_TIMEOUT_S = 5.0
#: Pause on the last frame before the live replay plays again [s].
LOOP_PAUSE_S = 1.0
#: How often a live replay that holds its last frame checks for Ctrl-C [s].
HOLD_POLL_S = 0.5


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
    run_dir: str | os.PathLike[str], controller: str | Sequence[str] | None = None,
    zmq_url: str | None = None, loops: int | None = None, *,
    wait_for_browser: bool | None = None, hold: bool = True,
) -> None:
    """Show a run in a meshcat viewer and play it in real time, until Ctrl-C.

    Prints the viewer's URL first. The scene also holds the animation (paused), so a browser
    that connects to a persistent server later can replay it from meshcat's Animations menu.
    Ctrl-C (``KeyboardInterrupt``) stops the replay: the function then returns normally.

    Args:
        run_dir: the run folder.
        controller: which controller, or which controllers (default: every one of the run).
        zmq_url: a running meshcat server (``meshcat-server``) to draw in; ``None`` starts a
            server for the duration of the call.
        loops: how many times to play the motion (with :data:`LOOP_PAUSE_S` on the last
            frame in between); ``None``: until Ctrl-C.
        wait_for_browser: play only once a browser shows the viewer (it blocks until then);
            ``None`` waits when this call starts the server, whose URL nobody has opened yet.
        hold: after the last loop, keep the viewer (and its server) up on the last frame
            until Ctrl-C; ``False`` returns at once (and stops a server it started).

    Raises:
        RtdicError: as :func:`~rtdic.viz.html.write_html_replay`, or when no server answers
            at ``zmq_url``.
    """
    if loops is not None and loops < 0:
        raise RtdicError(f"loops must be >= 0, got {loops}")
    replays = load_replays(run_dir, [controller] if isinstance(controller, str) else controller)
    vis = _start_server() if zmq_url is None else _connect(zmq_url)
    try:
        print(f"meshcat viewer: {vis.url()}", flush=True)
        draw_scene(vis, replays)
        vis.set_animation(animation(vis, replays), play=False)
        if wait_for_browser or (wait_for_browser is None and zmq_url is None):
            print("open it in a browser: the replay starts when one connects (Ctrl-C stops)",
                  flush=True)
            _wait_for_browser(vis)
        _play(vis, replays, loops)
        if hold:
            print("replay done; the viewer stays up until Ctrl-C", flush=True)
            while True:
                time.sleep(HOLD_POLL_S)
    except KeyboardInterrupt:
        print("replay stopped", flush=True)
    finally:
        close_visualizer(vis)


def _play(vis: Any, replays: Sequence[Any], loops: int | None) -> None:
    """Play the frames in real time ``loops`` times (``None``: forever)."""
    times = max((r.times for r in replays), key=len)
    done = 0
    while loops is None or done < loops:
        if done:
            time.sleep(LOOP_PAUSE_S)
        start = time.perf_counter()
        for k, t in enumerate(times):
            time.sleep(max(0.0, start + float(t) - time.perf_counter()))
            show_frame(vis, replays, k)
        done += 1
