"""Progress bars of the command line: a run's per-controller bar, a study's point bar.

Both write to stderr only, and only what a terminal can show (a run's bar prints its final
line alone when stderr is not a terminal).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from rtdic.experiments.output import phase


class RunProgress:
    """A one-line text progress bar per controller on stderr (safe when not a terminal).

    Called as ``progress(name, fraction)`` while a controller runs; :meth:`end` closes its
    line at the simulated time reached, with ``DIVERGED`` when the run stopped early.
    """

    def __init__(self, names: Sequence[str], stream: Any = None):
        self.names = list(names)
        self.stream = stream if stream is not None else sys.stderr
        self.start = time.perf_counter()
        self._last = -4
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def __call__(self, name: str, fraction: float) -> None:
        """Show ``name`` at ``fraction`` of its duration (redrawn every 4 %, on a terminal)."""
        if 0.0 < fraction < 1.0:
            phase.enter("simulating")
        if fraction >= 1.0:
            self.end(name, 1.0)
            return
        pct = int(100 * fraction)
        if pct // 4 == self._last // 4 or not self._tty:
            return
        self._last = pct
        self._write(name, fraction, "")

    def end(self, name: str, fraction: float, diverged: str = "") -> None:
        """The controller's last line: the fraction of the duration reached, and why it stopped.

        Args:
            name: the controller.
            fraction: simulated time reached / duration (1 for a complete run).
            diverged: the reason the run stopped early (``""``: it did not).
        """
        self._write(name, fraction, f"  DIVERGED: {diverged}" if diverged else "", end="\n")
        self._last = -4

    def _write(self, name: str, fraction: float, tail: str, end: str = "") -> None:
        pct = int(100 * min(max(fraction, 0.0), 1.0))
        bar = "#" * (pct // 4) + "." * (25 - pct // 4)
        i = self.names.index(name) + 1 if name in self.names else 0
        elapsed = time.perf_counter() - self.start
        self.stream.write(f"\r[{i}/{len(self.names)}] {name:<14} [{bar}] {pct:3d}%  "
                          f"{elapsed:6.1f} s{tail}{end}")
        self.stream.flush()


def study_progress(quiet: bool, what: str) -> tuple[Callable[[int, int, int], None],
                                                     Callable[[], None]]:
    """A tqdm bar (points, ETA, done and failed counts) on stderr, silent when ``quiet``."""
    bar = None

    def update(done: int, failed: int, total: int) -> None:
        nonlocal bar
        if quiet:
            return
        if bar is None:
            from tqdm import tqdm

            tqdm.monitor_interval = 0  # no monitor thread beside the worker pool
            bar = tqdm(total=total, initial=done, desc=what, unit="pt", file=sys.stderr,
                       dynamic_ncols=True, smoothing=0.1)
        bar.total = total
        bar.n = done
        bar.set_postfix_str(f"done {done}, failed {failed}", refresh=True)

    def close() -> None:
        if bar is not None:
            bar.close()

    return update, close
