"""The results stage.

In: results in memory (a run's table and columns, the system it came from). Out: files
people and tools read, each written whole or not at all (``atomic``): CSV, Parquet, MAT
(``formats``), the run's JSON (``run_meta``,
``provenance``), plots by meaning (``layout`` decides the panels, ``panel_plot`` draws
them), figures of merit (``metrics``), report.html (``report/``), an SSP package of the
system (``ssp_export``); ``files`` runs a system and keeps all of these.
matplotlib is imported only where a plot is drawn.
"""
