<?xml version="1.0" encoding="UTF-8"?>
<!-- The cart-pole of qfi's reference paper as an FMI 2.0 FMU (sources/cartpole.c), written by
     hand for qfi and built by qfi fmu build (see README, FMI). -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="cartpole"
  guid="{5d2c83a1-7b4e-4f0a-9c61-0a9e3c2f7d14}"
  description="The cart-pole of qfi's reference paper, equations (3)-(5) as printed: a pole on a cart with friction and a spring, the force u + xi on the cart"
  generationTool="qfi (written by hand)"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="cartpole" completedIntegratorStepNotNeeded="true" canNotUseMemoryManagementFunctions="true" canBeInstantiatedOnlyOncePerProcess="false">
    <SourceFiles>
      <File name="cartpole.c"/>
    </SourceFiles>
  </ModelExchange>
  <CoSimulation modelIdentifier="cartpole" canHandleVariableCommunicationStepSize="true" canNotUseMemoryManagementFunctions="true" canBeInstantiatedOnlyOncePerProcess="false">
    <SourceFiles>
      <File name="cartpole.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit rad="1" s="-1"/>
    </Unit>
    <Unit name="rad/s2">
      <BaseUnit rad="1" s="-2"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors"/>
    <Category name="logAll" description="everything"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="20.0" stepSize="0.001"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="theta" valueReference="0" description="pole angle from upright (a continuous state)" causality="output" variability="continuous" initial="exact">
      <Real unit="rad" start="0.17453292519943295"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="dtheta" valueReference="1" description="pole angular velocity (a continuous state)" causality="output" variability="continuous" initial="exact">
      <Real unit="rad/s" start="0.1"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="z" valueReference="2" description="cart position (a continuous state)" causality="output" variability="continuous" initial="exact">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="dz" valueReference="3" description="cart velocity (a continuous state)" causality="output" variability="continuous" initial="exact">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="der(theta)" valueReference="4" description="the derivative of theta" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="1"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="der(dtheta)" valueReference="5" description="the derivative of dtheta: equation (3) as printed" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="2"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="der(z)" valueReference="6" description="the derivative of z" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="3"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="der(dz)" valueReference="7" description="the derivative of dz: equation (4) as printed" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="4"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="u" valueReference="8" description="the command: a force on the cart" causality="input" variability="continuous">
      <Real unit="N" start="0.0"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="xi" valueReference="9" description="the disturbance: a force on the cart, added to u" causality="input" variability="continuous">
      <Real unit="N" start="0.0"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="m_c" valueReference="10" description="cart mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" start="1.0"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="m" valueReference="11" description="pole mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" start="0.1"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="l" valueReference="12" description="pole half-length" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.54"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="k" valueReference="13" description="pole friction (N.m.s)" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.4"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="a1" valueReference="14" description="cart friction (N.s/m)" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.1"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="a2" valueReference="15" description="cart spring (N/m)" causality="parameter" variability="fixed" initial="exact">
      <Real start="5.0"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="g" valueReference="16" description="gravity" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" start="9.8"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="solver_step" valueReference="17" description="Co-Simulation: the longest sub-step of the FMU's own Runge-Kutta solver" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="0.001"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1"/>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="4"/>
    </Outputs>
    <Derivatives>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
