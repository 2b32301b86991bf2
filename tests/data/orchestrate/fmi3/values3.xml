<?xml version="1.0" encoding="UTF-8"?>
<!-- Test-only FMI 3.0 FMU with Binary, UInt32, Int64 and UInt64 parameters, UInt32, Int64 and UInt64 inputs passed to outputs (tests/data/orchestrate/fmi3/values3.c). -->
<fmiModelDescription fmiVersion="3.0" modelName="Values3"
  instantiationToken="{3f1c2a10-0000-4000-8000-values3fmi30}"
  description="Test FMU: a Binary parameter and its length, byte sum and first byte; UInt32, Int64, UInt64 parameters, inputs and outputs"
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
    <UInt32 name="u32" valueReference="12" causality="input" variability="discrete" start="0"/>
    <Int64 name="i64" valueReference="13" causality="input" variability="discrete" start="0"/>
    <UInt64 name="u64" valueReference="14" causality="input" variability="discrete" start="0"/>
    <UInt32 name="y32" valueReference="15" causality="output" variability="discrete"/>
    <Int64 name="y64" valueReference="16" causality="output" variability="discrete"/>
    <UInt64 name="yu64" valueReference="17" causality="output" variability="discrete"/>
    <UInt32 name="o32" valueReference="18" causality="output" variability="discrete"/>
    <Int64 name="o64" valueReference="19" causality="output" variability="discrete"/>
    <UInt64 name="ou64" valueReference="20" causality="output" variability="discrete"/>
    <Int64 name="ai" valueReference="21" causality="input" variability="discrete" start="0">
      <Dimension start="8"/>
    </Int64>
    <Int64 name="ao" valueReference="22" causality="output" variability="discrete">
      <Dimension start="8"/>
    </Int64>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies=""/>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="4" dependencies=""/>
    <Output valueReference="8" dependencies=""/>
    <Output valueReference="9" dependencies=""/>
    <Output valueReference="10" dependencies=""/>
    <Output valueReference="11" dependencies=""/>
    <Output valueReference="15" dependencies="12"/>
    <Output valueReference="16" dependencies="13"/>
    <Output valueReference="17" dependencies="14"/>
    <Output valueReference="18" dependencies=""/>
    <Output valueReference="19" dependencies=""/>
    <Output valueReference="20" dependencies=""/>
    <Output valueReference="22" dependencies="21"/>
  </ModelStructure>
</fmiModelDescription>
