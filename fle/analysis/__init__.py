"""Analysis of run folders, and of nothing else (runs are data; the trainer is never imported):

- ``fle.analysis.runs``: reading run folders (``Run``, ``find_runs``, ``read_run``, ``group_runs``,
  ``curve``, ``final_value``, ``band``);
- ``fle.analysis.stats``: the statistics (``mean_se``, ``welch``, ``mann_whitney``, ``holm``,
  ``Comparison``, ``compare``, ``adjust``, ``spearman``);
- ``fle.analysis.tables``: the summary tables and CSV files, the paper's Table 1, the onset table;
- ``fle.analysis.plots``: the figures (matplotlib);
- ``fle.analysis.report``: ``fle report``, the command that writes all of them.
"""
