<?xml version="1.0" encoding="UTF-8"?>
<!-- Test-only FMI 3.0 FMU with clocks (tests/data/orchestrate/fmi3/clocks4.c). -->
<fmiModelDescription fmiVersion="3.0" modelName="Clocks4"
  instantiationToken="{3f1c2a10-0000-4000-8000-clocks4fmi30}"
  description="Test FMU: an input clock off the step grid with a clocked input, a tunable input clock"
  generationTool="hand-written" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Clocks4" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="false" hasEventMode="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Clock name="cin" valueReference="1" causality="input" variability="discrete" intervalVariability="constant" intervalDecimal="0.015"/>
    <Clock name="ctun" valueReference="2" causality="input" variability="discrete" intervalVariability="tunable" intervalDecimal="0.1"/>
    <Float64 name="ui" valueReference="3" causality="input" variability="discrete" clocks="1" start="0"/>
    <Float64 name="last" valueReference="4" causality="output" variability="discrete" clocks="1" initial="exact" start="0"/>
    <Int32 name="n_in" valueReference="5" causality="output" variability="discrete" initial="exact" start="0"/>
    <Float64 name="t_in" valueReference="6" causality="output" variability="discrete" initial="exact" start="0"/>
    <Int32 name="n_tun" valueReference="7" causality="output" variability="discrete" initial="exact" start="0"/>
    <Float64 name="t_tun" valueReference="8" causality="output" variability="discrete" initial="exact" start="0"/>
    <Int32 name="ui_sets" valueReference="9" causality="output" variability="discrete" initial="exact" start="0"/>
    <Float64 name="y" valueReference="10" causality="output" variability="continuous"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="4" dependencies=""/>
    <Output valueReference="5" dependencies=""/>
    <Output valueReference="6" dependencies=""/>
    <Output valueReference="7" dependencies=""/>
    <Output valueReference="8" dependencies=""/>
    <Output valueReference="9" dependencies=""/>
    <Output valueReference="10" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
