"""A closed standard output (``rtdic check CONFIG | head -1``) ends a command quietly."""

from __future__ import annotations

import os
import select
import sys


def stdout_closed() -> bool:
    """Whether standard output is a pipe whose reader has gone; if so, silence it.

    Called on a :class:`BrokenPipeError`: it tells a closed stdout from another broken pipe
    (a socket), and points stdout at ``/dev/null`` so that the interpreter's final flush does
    not print a second traceback (Python's documented remedy, ``signal`` module notes).
    """
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        pass
    except (OSError, ValueError):
        return False
    else:
        if not _pipe_gone(sys.stdout):
            return False
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    finally:
        os.close(devnull)
    return True


def _pipe_gone(stream: object) -> bool:
    """Whether ``stream``'s file is a pipe without a reader (``poll`` reports an error on it)."""
    try:
        fd = stream.fileno()  # type: ignore[attr-defined]
        poller = select.poll()
        poller.register(fd, select.POLLOUT)
        return any(ev & (select.POLLERR | select.POLLHUP) for _, ev in poller.poll(0))
    except (OSError, ValueError, AttributeError):
        return False
