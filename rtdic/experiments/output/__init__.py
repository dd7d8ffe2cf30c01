"""What a run writes and prints: results, the run folder, its summary, the terminal.

* :mod:`~rtdic.experiments.output.results`: :class:`Results` of a run, saved as a run folder,
  and :class:`RunFolder` / :func:`load_run` to read one back (contract);
* :mod:`~rtdic.experiments.output.summary`: the typed ``summary.json`` (contract);
* :mod:`~rtdic.experiments.output.runfolder`: safe names, a checked output folder, the atomic
  whole-folder swap;
* :mod:`~rtdic.experiments.output.terminal`: what ``rtdic check`` and ``rtdic run`` print;
  :mod:`~rtdic.experiments.output.progress` its progress bars;
* signals: :mod:`~rtdic.experiments.output.rescue` (keeping finished simulations),
  :mod:`~rtdic.experiments.output.phase` (named phases of a command),
  :mod:`~rtdic.experiments.output.pipes` (a closed standard output).
"""
