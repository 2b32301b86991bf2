<?xml version="1.0" encoding="UTF-8"?>
<!-- Test-only FMI 3.0 FMU for the orchestrator's tests (tests/data/orchestrate/fmi3/gain3.c). -->
<fmiModelDescription fmiVersion="3.0" modelName="Gain3"
  instantiationToken="{3f1c2a10-0000-4000-8000-gain3fmi3000}"
  description="Test FMU: y = k*u (feedthrough), x' = u (explicit Euler), no = 3*ni, bo = !bi"
  generationTool="hand-written" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Gain3" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true" canBeInstantiatedOnlyOncePerProcess="false"/>
  <UnitDefinitions>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <EnumerationType name="Mode">
      <Item name="slow" value="1"/><Item name="fast" value="2"/><Item name="off" value="3"/>
    </EnumerationType>
  </TypeDefinitions>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="u" valueReference="1" causality="input" variability="continuous" start="0" unit="rad"/>
    <Float64 name="y" valueReference="2" causality="output" variability="continuous" unit="rad"/>
    <Float64 name="x" valueReference="3" causality="output" variability="continuous" initial="exact" start="0"/>
    <Float64 name="k" valueReference="4" causality="parameter" variability="fixed" start="2"/>
    <Int32 name="ni" valueReference="5" causality="input" variability="discrete" start="0"/>
    <Int32 name="no" valueReference="6" causality="output" variability="discrete"/>
    <Int32 name="steps" valueReference="7" causality="output" variability="discrete" initial="exact" start="0"/>
    <Float64 name="t_end" valueReference="8" causality="parameter" variability="fixed" start="1e300"/>
    <Boolean name="bi" valueReference="9" causality="input" variability="discrete" start="false"/>
    <Boolean name="bo" valueReference="10" causality="output" variability="discrete"/>
    <Float64 name="discard_at" valueReference="11" causality="parameter" variability="fixed" start="1e300"/>
    <Float64 name="h_max" valueReference="13" causality="parameter" variability="fixed" start="1e300"/>
    <Int64 name="big" valueReference="14" causality="output" variability="discrete"/>
    <Float32 name="f32in" valueReference="15" causality="input" variability="continuous" start="0"/>
    <Float32 name="f32out" valueReference="16" causality="output" variability="continuous"/>
    <Int8 name="i8in" valueReference="17" causality="input" variability="discrete" start="0"/>
    <Int8 name="i8out" valueReference="18" causality="output" variability="discrete"/>
    <UInt16 name="u16out" valueReference="19" causality="output" variability="discrete"/>
    <Enumeration name="mode" declaredType="Mode" valueReference="20" causality="parameter" variability="fixed" start="2"/>
    <Enumeration name="modeout" declaredType="Mode" valueReference="21" causality="output" variability="discrete"/>
    <Float64 name="va" valueReference="22" causality="input" variability="continuous" start="1 2 3">
      <Dimension start="3"/>
    </Float64>
    <Float64 name="vb" valueReference="23" causality="output" variability="continuous">
      <Dimension start="3"/>
    </Float64>
    <Float64 name="mat" valueReference="24" causality="output" variability="continuous">
      <Dimension valueReference="25"/>
      <Dimension start="2"/>
    </Float64>
    <UInt64 name="nrows" valueReference="25" causality="structuralParameter" variability="fixed" start="2"/>
    <String name="label" valueReference="12" causality="parameter" variability="fixed">
      <Start value="gain3"/>
    </String>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies="1"/>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="6" dependencies="5"/>
    <Output valueReference="7" dependencies=""/>
    <Output valueReference="10" dependencies="9"/>
    <Output valueReference="14" dependencies=""/>
    <Output valueReference="16" dependencies="15"/>
    <Output valueReference="18" dependencies="17"/>
    <Output valueReference="19" dependencies=""/>
    <Output valueReference="21" dependencies=""/>
    <Output valueReference="23" dependencies="22"/>
    <Output valueReference="24" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
