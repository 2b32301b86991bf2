<?xml version="1.0" encoding="UTF-8"?>
<!-- Test-only FMI 3.0 FMU with event mode (tests/data/orchestrate/fmi3/events3.c). -->
<fmiModelDescription fmiVersion="3.0" modelName="Events3"
  instantiationToken="{3f1c2a10-0000-4000-8000-events3fmi30}"
  description="Test FMU: x' = u; time events every period; state events at x = level"
  generationTool="hand-written" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Events3" canHandleVariableCommunicationStepSize="true"
    hasEventMode="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="u" valueReference="1" causality="input" variability="continuous" start="0"/>
    <Float64 name="x" valueReference="2" causality="output" variability="continuous" initial="exact" start="0"/>
    <Int32 name="n" valueReference="3" causality="output" variability="discrete" initial="exact" start="0"/>
    <Int32 name="m" valueReference="4" causality="output" variability="discrete" initial="exact" start="0"/>
    <Float64 name="level" valueReference="5" causality="output" variability="discrete" initial="exact" start="0.5"/>
    <Float64 name="period" valueReference="6" causality="parameter" variability="fixed" start="0.25"/>
    <Boolean name="signal_time" valueReference="7" causality="parameter" variability="fixed" start="false"/>
    <Int32 name="max_m" valueReference="8" causality="parameter" variability="fixed" start="1000"/>
    <Int32 name="q" valueReference="9" causality="output" variability="discrete" initial="exact" start="0"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies=""/>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="4" dependencies=""/>
    <Output valueReference="5" dependencies=""/>
    <Output valueReference="9" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
