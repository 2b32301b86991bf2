"""Parameter estimation: FMU parameters and initial states fitted to measured data
(docs/estimation.md)."""
