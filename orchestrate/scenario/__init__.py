"""The input stage.

In: a scenario file (YAML, or an SSP package) and the files it names (tables, point files).
Out: a validated :class:`~orchestrate.scenario.schema.Scenario` that remembers where each of
its values was written (file, line, column), or a UserError naming that place and the fix.

source         reading input files; YAML with the position of every node
schema_errors  the strict base model; pydantic errors as one file:line:col message
schema         the scenario schema
stimuli        each stimulus type: its schema and its evaluation; table files
values         stimulus and start values as Integer/Boolean (one rule)
point          operating-point files (``start_from``)
load           ``load_scenario``: a YAML file or an SSP package
ssp/           reading SSP packages
"""
