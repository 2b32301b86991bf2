"""Everything that knows an FMI version.

In: an .fmu file. Out: its version-free description (variables with causality, variability,
type, unit and declared range; capability flags; the default experiment) and live instances
the master drives through one interface (set and get by type, step, save and restore the
FMU state, terminate, status and log), with the C names and types of the step-loop
functions for the loop writers.

names        statuses (``Status``), an instance's life cycle (``SlaveState``), variable
             types, ``FmuFailure``: version-free
description  the version-free model description: ``read_model`` -> ``FmuModel`` (``Variable``,
             ``Declared`` ranges, ``Capabilities``, ``DefaultExperiment``)
instance     the version-free interface: ``Instance`` (co-simulation), ``PointInstance``
             (trim, linearize), ``RawCalls`` and ``Version`` (C names and types), the log
fmu_io       the thin dispatch: extraction, and the version module that makes the instances
archive      FMUs and SSP packages checked before they are extracted, and extracted checked
binary       an FMU's library checked before it is loaded (what the version module needs)
v2           FMI 2.0 on fmpy.fmi2
v3           FMI 3.0 Co-Simulation on fmpy.fmi3 (docs/scenario.md, "FMI 3.0")
v3_point     FMI 3.0 at operating points (trim, linearize), on v3's library and names
info         an FMU's interface table (``orchestrate info``)

Nothing outside this package imports fmpy's version modules or names an FMI version's
functions (tests/test_structure.py).
"""
