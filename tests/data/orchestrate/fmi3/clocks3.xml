<?xml version="1.0" encoding="UTF-8"?>
<!-- Test-only FMI 3.0 FMU with clocks (tests/data/orchestrate/fmi3/clocks3.c). -->
<fmiModelDescription fmiVersion="3.0" modelName="Clocks3"
  instantiationToken="{3f1c2a10-0000-4000-8000-clocks3fmi30}"
  description="Test FMU: an input and an output time-based periodic clock"
  generationTool="hand-written" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Clocks3" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="false" hasEventMode="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Clock name="cin" valueReference="1" causality="input" variability="discrete" intervalVariability="constant" intervalDecimal="0.05"/>
    <Clock name="cout" valueReference="2" causality="output" variability="discrete" intervalVariability="fixed" intervalDecimal="0.1" shiftDecimal="0.03"/>
    <Int32 name="count" valueReference="3" causality="output" variability="discrete" clocks="1" initial="exact" start="0"/>
    <Float64 name="sample" valueReference="4" causality="output" variability="discrete" clocks="2" initial="exact" start="0"/>
    <Float64 name="u" valueReference="5" causality="input" variability="continuous" start="0"/>
    <Int32 name="got" valueReference="6" causality="output" variability="discrete" initial="exact" start="0"/>
    <Int32 name="sets" valueReference="7" causality="output" variability="discrete" initial="exact" start="0"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies=""/>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="4" dependencies=""/>
    <Output valueReference="6" dependencies=""/>
    <Output valueReference="7" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
