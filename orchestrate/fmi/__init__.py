"""Everything that knows an FMI version.

In: an .fmu file. Out: its version-free description (variables with causality, variability,
type, unit and declared range; capability flags; the default experiment) and live instances
the master drives through one interface (set and get by type, step, save and restore the
FMU state, terminate, status and log).

names    FMI statuses (``Status``), an instance's life cycle (``SlaveState``), variable
         types, ``FmuFailure``
fmu_io   fmpy: the model description, extraction, instances, raw calls, logging
archive  FMUs and SSP packages checked before they are extracted, and extracted checked
binary   an FMU's library checked before fmpy loads it
info     an FMU's interface table (``orchestrate info``)
"""
