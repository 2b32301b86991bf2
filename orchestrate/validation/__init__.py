"""The validation stage.

In: scenarios with a ``validation:`` section and their reference trajectories. Out: the
comparison of a run with its reference (``compare``: table, plot, JSON, pass or fail),
several scenarios in one call (``suite``), and JUnit XML for CI (``junit``).
"""
