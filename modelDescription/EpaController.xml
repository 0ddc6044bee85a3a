<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="EpaController" guid="{f82fa5a9-6b55-b217-28df-0f0f7b59691e}" description="2-DOF pole-placement controller (RST) with dead-zone compensation (PP, NGIDZ, FFIDZ) for an electro-pneumatic positioning axis" version="0.1.0" generationTool="epa 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="EpaController" canHandleVariableCommunicationStepSize="false" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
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
  <TypeDefinitions>
    <SimpleType name="Mode" description="Dead-zone compensation of the pole-placement command">
      <Enumeration>
        <Item name="PP" value="1" description="Plain pole placement: u = u_pp"/>
        <Item name="NGIDZ" value="2" description="Cascade inverse dead-zone: u = DZ^-1(u_pp)"/>
        <Item name="FFIDZ" value="3" description="Feed-forward switching inverse dead-zone (paper eq. 11): u = u_pp + u_ff"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Warnings: something looks wrong but the computation continues"/>
    <Category name="logStatusError" description="Errors: misuse of the FMI API or invalid parameters; the call returns fmi2Error"/>
    <Category name="logStatusFatal" description="Fatal errors: the instance cannot continue"/>
    <Category name="logAll" description="Debug detail: calls, designs, parameter summaries"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="3.0" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="r" valueReference="0" description="Reference position r(t_k)" causality="input" variability="continuous">
      <Real unit="m" displayUnit="mm" start="0.0"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="y" valueReference="1" description="Measured piston position y(t_k)" causality="input" variability="continuous">
      <Real unit="m" displayUnit="mm" start="0.0"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="u" valueReference="2" description="Valve command u(t_k), computed from r(t_k) and y(t_k) (direct feedthrough), limited to +-u_max" causality="output" variability="discrete" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="a[1]" valueReference="10" description="ARX denominator coefficient a_1: A(q) = 1 + a_1 q^-1 + ... + a_na q^-na (MATLAB arx convention); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real start="-2.5088133094910043"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="a[2]" valueReference="11" description="ARX denominator coefficient a_2: A(q) = 1 + a_1 q^-1 + ... + a_na q^-na (MATLAB arx convention); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real start="2.0610489819736686"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="a[3]" valueReference="12" description="ARX denominator coefficient a_3: A(q) = 1 + a_1 q^-1 + ... + a_na q^-na (MATLAB arx convention); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real start="-0.5522356724826643"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="a[4]" valueReference="13" description="ARX denominator coefficient a_4: A(q) = 1 + a_1 q^-1 + ... + a_na q^-na (MATLAB arx convention); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="b[1]" valueReference="20" description="ARX numerator coefficient b_1: B(q) = b_1 + b_2 q^-1 + ..., acting on the dead-zone output u_d(t - nk); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/V" start="6.799228098537637e-5"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="b[2]" valueReference="21" description="ARX numerator coefficient b_2: B(q) = b_1 + b_2 q^-1 + ..., acting on the dead-zone output u_d(t - nk); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/V" start="0.0"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="b[3]" valueReference="22" description="ARX numerator coefficient b_3: B(q) = b_1 + b_2 q^-1 + ..., acting on the dead-zone output u_d(t - nk); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/V" start="0.0"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="b[4]" valueReference="23" description="ARX numerator coefficient b_4: B(q) = b_1 + b_2 q^-1 + ..., acting on the dead-zone output u_d(t - nk); 0 beyond the order" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/V" start="0.0"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="nk" valueReference="30" description="ARX input delay in samples (&gt;= 1: no direct feedthrough)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="4" start="1"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="deadzone.b_l" valueReference="31" description="Dead-zone left break point (&lt;= 0): u_d = m_l (u - b_l) for u &lt; b_l" causality="parameter" variability="fixed" initial="exact">
      <Real unit="V" max="0.0" start="-0.9216208605356472"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="deadzone.b_r" valueReference="32" description="Dead-zone right break point (&gt;= 0): u_d = m_r (u - b_r) for u &gt; b_r" causality="parameter" variability="fixed" initial="exact">
      <Real unit="V" min="0.0" start="0.9261454621031981"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="deadzone.m_l" valueReference="33" description="Dead-zone left slope (&gt; 0; normalisation (m_l + m_r)/2 = 1, gain in B)" causality="parameter" variability="fixed" initial="exact">
      <Real min="0.0" start="0.8203779090298483"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="deadzone.m_r" valueReference="34" description="Dead-zone right slope (&gt; 0; normalisation (m_l + m_r)/2 = 1, gain in B)" causality="parameter" variability="fixed" initial="exact">
      <Real min="0.0" start="1.1796220909701516"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="Ts" valueReference="36" description="Sample period; fmi2DoStep accepts Ts or a whole multiple of it" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="1e-6" start="0.01"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="mode" valueReference="40" description="Which command is sent: PP, NGIDZ or FFIDZ (the default)" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="Mode" start="3"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="poles.zeta" valueReference="41" description="Damping ratio of the dominant desired closed-loop pole pair" causality="parameter" variability="fixed" initial="exact">
      <Real min="0.0" start="2.0"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="poles.wn" valueReference="42" description="Natural frequency of the dominant pole pair (mapped by z = exp(s Ts)); other poles at the origin" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="0.0" start="9.0"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="lc" valueReference="43" description="FFIDZ feed-forward weight, 0 &lt; lc &lt;= 1 (limits chattering)" causality="parameter" variability="fixed" initial="exact">
      <Real min="0.0" max="1.0" start="0.6"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="e_se" valueReference="44" description="FFIDZ steady-state band: the feed-forward acts while |r - y| &lt;= e_se" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" min="0.0" start="0.025"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="u_max" valueReference="45" description="Command limit: u is clipped to [-u_max, u_max]" causality="parameter" variability="fixed" initial="exact">
      <Real unit="V" min="0.0" start="5.0"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="F[0]" valueReference="50" description="Coefficient of q^-0 in F(q) of F u = H r - G y (F[0] = 1; 0 beyond deg F = nb + nk - 1)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="F[1]" valueReference="51" description="Coefficient of q^-1 in F(q) of F u = H r - G y (F[0] = 1; 0 beyond deg F = nb + nk - 1)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="F[2]" valueReference="52" description="Coefficient of q^-2 in F(q) of F u = H r - G y (F[0] = 1; 0 beyond deg F = nb + nk - 1)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="F[3]" valueReference="53" description="Coefficient of q^-3 in F(q) of F u = H r - G y (F[0] = 1; 0 beyond deg F = nb + nk - 1)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="F[4]" valueReference="54" description="Coefficient of q^-4 in F(q) of F u = H r - G y (F[0] = 1; 0 beyond deg F = nb + nk - 1)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="F[5]" valueReference="55" description="Coefficient of q^-5 in F(q) of F u = H r - G y (F[0] = 1; 0 beyond deg F = nb + nk - 1)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 30 -->
    <ScalarVariable name="F[6]" valueReference="56" description="Coefficient of q^-6 in F(q) of F u = H r - G y (F[0] = 1; 0 beyond deg F = nb + nk - 1)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 31 -->
    <ScalarVariable name="F[7]" valueReference="57" description="Coefficient of q^-7 in F(q) of F u = H r - G y (F[0] = 1; 0 beyond deg F = nb + nk - 1)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 32 -->
    <ScalarVariable name="G[0]" valueReference="60" description="Coefficient of q^-0 in G(q) of F u = H r - G y (0 beyond deg G = na - 1)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real unit="V/m"/>
    </ScalarVariable>
    <!-- 33 -->
    <ScalarVariable name="G[1]" valueReference="61" description="Coefficient of q^-1 in G(q) of F u = H r - G y (0 beyond deg G = na - 1)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real unit="V/m"/>
    </ScalarVariable>
    <!-- 34 -->
    <ScalarVariable name="G[2]" valueReference="62" description="Coefficient of q^-2 in G(q) of F u = H r - G y (0 beyond deg G = na - 1)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real unit="V/m"/>
    </ScalarVariable>
    <!-- 35 -->
    <ScalarVariable name="G[3]" valueReference="63" description="Coefficient of q^-3 in G(q) of F u = H r - G y (0 beyond deg G = na - 1)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real unit="V/m"/>
    </ScalarVariable>
    <!-- 36 -->
    <ScalarVariable name="H" valueReference="70" description="Reference gain H = T(1)/B(1) of F u = H r - G y (unit static gain r -&gt; y)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real unit="V/m"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="1 2"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3"/>
      <Unknown index="24" dependencies="4 5 6 7 8 9 10 11 12 17 19 20"/>
      <Unknown index="25" dependencies="4 5 6 7 8 9 10 11 12 17 19 20"/>
      <Unknown index="26" dependencies="4 5 6 7 8 9 10 11 12 17 19 20"/>
      <Unknown index="27" dependencies="4 5 6 7 8 9 10 11 12 17 19 20"/>
      <Unknown index="28" dependencies="4 5 6 7 8 9 10 11 12 17 19 20"/>
      <Unknown index="29" dependencies="4 5 6 7 8 9 10 11 12 17 19 20"/>
      <Unknown index="30" dependencies="4 5 6 7 8 9 10 11 12 17 19 20"/>
      <Unknown index="31" dependencies="4 5 6 7 8 9 10 11 12 17 19 20"/>
      <Unknown index="32" dependencies="4 5 6 7 8 9 10 11 12 17 19 20"/>
      <Unknown index="33" dependencies="4 5 6 7 8 9 10 11 12 17 19 20"/>
      <Unknown index="34" dependencies="4 5 6 7 8 9 10 11 12 17 19 20"/>
      <Unknown index="35" dependencies="4 5 6 7 8 9 10 11 12 17 19 20"/>
      <Unknown index="36" dependencies="4 5 6 7 8 9 10 11 12 17 19 20"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
