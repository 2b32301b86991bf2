<?xml version="1.0" encoding="UTF-8"?>
<!-- Test-only FMI 3.0 FMU with a Binary parameter (tests/data/orchestrate/fmi3/values3.c). -->
<fmiModelDescription fmiVersion="3.0" modelName="Values3"
  instantiationToken="{3f1c2a10-0000-4000-8000-values3fmi30}"
  description="Test FMU: a Binary parameter and its length, byte sum and first byte"
  generationTool="hand-written" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Values3" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Binary name="blob" valueReference="1" causality="parameter" variability="fixed">
      <Start value="0102"/>
    </Binary>
    <Int32 name="blen" valueReference="2" causality="output" variability="discrete"/>
    <Int32 name="bsum" valueReference="3" causality="output" variability="discrete"/>
    <Int32 name="bfirst" valueReference="4" causality="output" variability="discrete"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies=""/>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="4" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
