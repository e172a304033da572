"""Studies: many runs from one spec, on Dask, into one Parquet table (``vehicle-dcc study``; docs/studies.md).

- ``spec``: the spec format, validated in full before anything runs, expanded lazily into
  :class:`vehicle_dcc.sim.batch.RunTask` (``scenarios``: its scenario entries and road families);
- ``runner``: the executors (a LocalCluster, a running Dask scheduler, or this process), bounded
  submission, resume by key, Ctrl-C handling, the progress line;
- ``table``: the results table, written in batches that stay valid whatever moment an interrupt hits;
- ``report``: ``vehicle-dcc study report``: ratios to HPS per controller and scenario family, and the figures.
"""
