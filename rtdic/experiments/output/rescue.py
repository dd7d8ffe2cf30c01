"""Keeping finished simulations when a signal strikes after them, while or before saving.

``rtdic run`` saves the run folder once every simulation has finished. A Ctrl-C or SIGTERM in
that window (figures being drawn, the swap not done) must not lose the simulations: the
command saves them again at once, without figures (logs and ``summary.json`` take a fraction
of a second), marked ``"interrupted": {"while": "saving", ...}``, and says where they are. A
second signal during that save abandons it and leaves the previous run folder as it was.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rtdic.experiments.output import phase

if TYPE_CHECKING:
    from rtdic.experiments.output.results import Results


def save_after_signal(results: Results, out: str | os.PathLike[str],
                      tde_check: dict[str, Any] | None = None) -> Path:
    """Save ``results`` (complete simulations) without figures after a signal; the folder.

    Raises:
        KeyboardInterrupt: a second signal during this save (the previous folder is intact).
    """
    print("\ninterrupted after every simulation had finished: saving their logs and summary "
          "without figures (Ctrl-C again to abandon) ...", file=sys.stderr, flush=True)
    results.interrupted_saving = True
    try:
        phase.enter("rescuing")
        folder = results.save(out, figures=False, tde_check=tde_check)
    except KeyboardInterrupt:
        print(f"abandoned: {out} is as it was before this run", file=sys.stderr, flush=True)
        raise
    print(f"run folder (every simulation finished; interrupted while saving: no figures): "
          f"{folder}", file=sys.stderr, flush=True)
    return folder
