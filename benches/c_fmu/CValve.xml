<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="CValve" guid="{c0a1e5b0-0003-4c1a-9e00-000000000003}"
  description="Valve spool as a first-order lag tau du/dt = u_cmd - u, exact on an internal step h: a stand-in for a vendor valve FMU"
  generationTool="epa benches/c_fmu" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="CValve" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="u_cmd" valueReference="0" causality="input" variability="continuous" description="valve command from the controller">
      <Real unit="V" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="output" variability="continuous" initial="calculated" description="spool position, in volts of command">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="tau" valueReference="2" causality="parameter" variability="fixed" description="spool time constant">
      <Real unit="s" start="0.005" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="h" valueReference="3" causality="parameter" variability="fixed" description="internal solver step">
      <Real unit="s" start="0.001"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
