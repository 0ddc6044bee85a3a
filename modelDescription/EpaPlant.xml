<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="EpaPlant" guid="{5cfe860c-5252-64f6-1954-1bc6e16d0505}" description="Hammerstein model of an electro-pneumatic positioning axis: asymmetric valve dead-zone followed by an ARX model" version="0.1.0" generationTool="epa 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="EpaPlant" canHandleVariableCommunicationStepSize="false" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="mm" factor="1000.0"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="V">
      <BaseUnit kg="1" m="2" s="-3" A="-1"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="m/V">
      <BaseUnit kg="-1" m="-1" s="3" A="1"/>
      <DisplayUnit name="mm/V" factor="1000.0"/>
    </Unit>
    <Unit name="V/m">
      <BaseUnit kg="1" m="1" s="-3" A="-1"/>
      <DisplayUnit name="V/mm" factor="0.001"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Warnings: something looks wrong but the computation continues"/>
    <Category name="logStatusError" description="Errors: misuse of the FMI API or invalid parameters; the call returns fmi2Error"/>
    <Category name="logStatusFatal" description="Fatal errors: the instance cannot continue"/>
    <Category name="logAll" description="Debug detail: calls, designs, parameter summaries"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="3.0" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="u" valueReference="0" description="Valve command relative to the spool null, held over the communication step" causality="input" variability="continuous">
      <Real unit="V" start="0.0"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="y" valueReference="1" description="Piston position y(t_k) at the current communication point (no direct feedthrough from u)" causality="output" variability="discrete" initial="calculated">
      <Real unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="a[1]" valueReference="10" description="ARX denominator coefficient a_1: A(q) = 1 + a_1 q^-1 + ... + a_na q^-na (MATLAB arx convention); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real start="-2.5088133094910043"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="a[2]" valueReference="11" description="ARX denominator coefficient a_2: A(q) = 1 + a_1 q^-1 + ... + a_na q^-na (MATLAB arx convention); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real start="2.0610489819736686"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="a[3]" valueReference="12" description="ARX denominator coefficient a_3: A(q) = 1 + a_1 q^-1 + ... + a_na q^-na (MATLAB arx convention); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real start="-0.5522356724826643"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="a[4]" valueReference="13" description="ARX denominator coefficient a_4: A(q) = 1 + a_1 q^-1 + ... + a_na q^-na (MATLAB arx convention); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="b[1]" valueReference="20" description="ARX numerator coefficient b_1: B(q) = b_1 + b_2 q^-1 + ..., acting on the dead-zone output u_d(t - nk); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/V" start="6.799228098537637e-5"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="b[2]" valueReference="21" description="ARX numerator coefficient b_2: B(q) = b_1 + b_2 q^-1 + ..., acting on the dead-zone output u_d(t - nk); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/V" start="0.0"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="b[3]" valueReference="22" description="ARX numerator coefficient b_3: B(q) = b_1 + b_2 q^-1 + ..., acting on the dead-zone output u_d(t - nk); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/V" start="0.0"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="b[4]" valueReference="23" description="ARX numerator coefficient b_4: B(q) = b_1 + b_2 q^-1 + ..., acting on the dead-zone output u_d(t - nk); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/V" start="0.0"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="nk" valueReference="30" description="ARX input delay in samples (&gt;= 1: no direct feedthrough)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="4" start="1"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="deadzone.b_l" valueReference="31" description="Dead-zone left break point (&lt;= 0): u_d = m_l (u - b_l) for u &lt; b_l" causality="parameter" variability="fixed" initial="exact">
      <Real unit="V" max="0.0" start="-0.9216208605356472"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="deadzone.b_r" valueReference="32" description="Dead-zone right break point (&gt;= 0): u_d = m_r (u - b_r) for u &gt; b_r" causality="parameter" variability="fixed" initial="exact">
      <Real unit="V" min="0.0" start="0.9261454621031981"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="deadzone.m_l" valueReference="33" description="Dead-zone left slope (&gt; 0; normalisation (m_l + m_r)/2 = 1, gain in B)" causality="parameter" variability="fixed" initial="exact">
      <Real min="0.0" start="0.8203779090298483"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="deadzone.m_r" valueReference="34" description="Dead-zone right slope (&gt; 0; normalisation (m_l + m_r)/2 = 1, gain in B)" causality="parameter" variability="fixed" initial="exact">
      <Real min="0.0" start="1.1796220909701516"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="Ts" valueReference="36" description="Sample period; fmi2DoStep accepts Ts or a whole multiple of it" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="1e-6" start="0.01"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="y0" valueReference="35" description="Start position: the model starts at rest at y = y0" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" start="0.0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="17"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
