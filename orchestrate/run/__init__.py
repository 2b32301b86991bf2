"""The run stage.

In: a validated scenario. Out: results in memory (:class:`~orchestrate.run.runner.RunData`:
the recorded table, its columns, how the run ended), from one pass: the system is built and
checked against its FMUs, the plan prepares every call, the step loop (generated as Python
or C, ``loop/``) steps the instances, the recorder keeps the values.

system          instances, variables, connections, the ``instance.variable`` resolver, live
                instances
models          each instance's model read from its FMU, sized by its structural parameters
graph           variable references, connections, Gauss-Seidel order, algebraic loops
arrays          FMI 3.0 arrays: connections element by element, inputs set as a whole
checks          checks before the run: declared ranges, capability flags, result size
signals         a recorded column as plots and files see it; how output.plots name signals
plan            values, reset, value buses, prepared calls, stimulus slots, the recorder
algorithms      Gauss-Seidel, Jacobi, step multiples: their part of the loop
staging         stimuli on the buses: their part of the loop
recorder        preallocated results, their part of the loop, partial runs, CSV
recovery        requested termination; checkpoints, rollback and retry of discarded steps
pacing          real-time pacing
runner          ``simulate``: a run as one pass
error_estimate  the coupling-error estimate (``--error-estimate``): step/2, Richardson
loop/           the step loop written in Python or C, compiled, run in chunks; the run's
                FMI calls in order (``loop.sequence``)
"""
