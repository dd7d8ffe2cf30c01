"""Studies: many points of one experiment file, run anywhere, one table at the end.

* :mod:`~rtdic.experiments.studies.study`: points, their keys, resumable runs;
* :mod:`~rtdic.experiments.studies.sweep` (grids) and
  :mod:`~rtdic.experiments.studies.montecarlo` (samples of ``uncertainty``);
* :mod:`~rtdic.experiments.studies.executors`: this process, a local pool or a Dask cluster;
* :mod:`~rtdic.experiments.studies.table` and :mod:`~rtdic.experiments.studies.report`: the
  table, the figures and the text summary of a study folder;
* :mod:`~rtdic.experiments.studies.inputs`: the files a point reads, and their digests.
"""
