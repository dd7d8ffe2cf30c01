"""Configuration: what an experiment file may say, and reading it strictly.

* :mod:`~rtdic.experiments.config.schema`: every key, its type, default, unit and allowed values
  (the types of the schema in :mod:`~rtdic.experiments.config.keys`, the ``uncertainty``
  section's in :mod:`~rtdic.experiments.config.uncertainty_keys`);
* :mod:`~rtdic.experiments.config.document`: YAML parsing, the document's bounds, ``--set``
  overrides, paths;
* :mod:`~rtdic.experiments.config.reader`: reading one mapping against its schema section;
* :mod:`~rtdic.experiments.config.reference`: the key reference (``docs/config.md``).
"""
