"""Stand-alone helper tools of the helicopter FMU project (reference model, scripts)."""
