"""Named phases of a command, and the hook that holds a process in one (for signal tests).

A test that signals ``rtdic run`` in a given phase must not guess how long a run takes: with
``RTDIC_HOLD=PHASE`` in its environment, the process prints ``rtdic: holding in phase PHASE``
to stderr when it enters that phase and waits there (signals are delivered as usual) for at
most ``RTDIC_HOLD_TIMEOUT`` seconds (default 60), then goes on. Without the variable,
:func:`enter` costs one dictionary look-up.

Phases: ``simulating`` (a controller's loop has computed at least one progress step),
``saving`` (the hidden ``.NAME.new-*`` folder exists and is being written),
``simulated`` (every requested simulation has finished, nothing is saved yet),
``rescuing`` (a signal struck after the simulations; their logs are being saved without
figures), ``point`` (a study's worker has started a point), ``study`` (a study has written
at least one point and waits for the next).
``RTDIC_HOLD`` may name several phases, separated by commas; each is held once.
"""

from __future__ import annotations

import os
import sys
import time

PHASES = ("simulating", "saving", "simulated", "rescuing", "point", "study")
_held: set[str] = set()


def enter(phase: str) -> None:
    """Mark that the process entered ``phase``; hold there when ``RTDIC_HOLD`` names it."""
    hold = os.environ.get("RTDIC_HOLD")
    if hold is None or phase in _held or phase not in hold.split(","):
        return
    _held.add(phase)  # once per process: a held phase is announced and held once
    try:
        timeout = float(os.environ.get("RTDIC_HOLD_TIMEOUT", "60"))
    except ValueError:
        timeout = 60.0
    print(f"rtdic: holding in phase {phase}", file=sys.stderr, flush=True)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        time.sleep(0.01)  # a signal's handler runs between these sleeps
