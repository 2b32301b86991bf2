"""SSP 1.0 packages: orchestrate writes a scenario as one (SystemStructure.ssd, every FMU
once in resources/) that orchestrate, libcosim and Ecos load, and reads packages back as
scenarios. Components, connectors, connections, units, parameter and start values (inline
parameter sets named "initial"), start and stop time are stated in SSP 1.0; the step also in
the OSP annotation libcosim reads; the rest of the scenario (step, tolerance, algorithm,
order, step multiples, stimuli, output) in an annotation of type
org.helicopter-fmu.orchestrate, so that reading the package back restores the scenario.
docs/ssp.md describes the package.

In: an .ssp file. Out: a scenario (the input stage's part of SSP; writing a package from a
built system is an output, :mod:`orchestrate.results.ssp_export`).

format      namespaces, names, numbers as text, the schema check
annotation  orchestrate's annotation, writing and reading side by side
reader      package -> plain data (like libcosim's ssp_parser)
loader      plain data -> scenario (like libcosim's ssp_loader)
"""

from orchestrate.scenario.ssp.format import (
    NSMAP,
    ORC,
    ORC_TYPE,
    OSP,
    OSP_TYPE,
    PARAMETER_SET,
    SSC,
    SSD,
    SSD_NAME,
    SSV,
    fmt_double,
    schema_errors,
)
from orchestrate.scenario.ssp.loader import PackageSource, load_ssp
from orchestrate.scenario.ssp.reader import Package, read_package

__all__ = [
    "NSMAP", "ORC", "ORC_TYPE", "OSP", "OSP_TYPE", "PARAMETER_SET", "SSC", "SSD", "SSD_NAME",
    "SSV", "Package", "PackageSource", "fmt_double", "load_ssp", "read_package",
    "schema_errors",
]
