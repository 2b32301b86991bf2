<?xml version="1.0" encoding="UTF-8"?>
<!-- Test-only FMI 3.0 FMU with Binary, UInt32, Int64 and UInt64 parameters (tests/data/orchestrate/fmi3/values3.c). -->
<fmiModelDescription fmiVersion="3.0" modelName="Values3"
  instantiationToken="{3f1c2a10-0000-4000-8000-values3fmi30}"
  description="Test FMU: a Binary parameter and its length, byte sum and first byte; UInt32, Int64, UInt64 parameters"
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
    <UInt32 name="w32" valueReference="5" causality="parameter" variability="fixed" start="7"/>
    <Int64 name="w64" valueReference="6" causality="parameter" variability="fixed" start="-7"/>
    <UInt64 name="wu64" valueReference="7" causality="parameter" variability="fixed" start="7"/>
    <Float64 name="d32" valueReference="8" causality="output" variability="discrete"/>
    <Float64 name="d64" valueReference="9" causality="output" variability="discrete"/>
    <Int32 name="m64" valueReference="10" causality="output" variability="discrete"/>
    <Int32 name="mu64" valueReference="11" causality="output" variability="discrete"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies=""/>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="4" dependencies=""/>
    <Output valueReference="8" dependencies=""/>
    <Output valueReference="9" dependencies=""/>
    <Output valueReference="10" dependencies=""/>
    <Output valueReference="11" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
