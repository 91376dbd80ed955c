<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="lag" guid="{6f3b1c2e-blockc-lag2}"
                     description="A first-order lag, dy/dt = (u - y) / T (blockc's tests)"
                     generationTool="blockc tests/fmus" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="lag" completedIntegratorStepNotNeeded="true"/>
  <CoSimulation modelIdentifier="lag" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous">
      <Real start="1"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous"
                    initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="T" valueReference="2" causality="parameter" variability="fixed">
      <Real start="0.1" unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="y0" valueReference="3" causality="parameter" variability="fixed">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="e" valueReference="4" causality="output" variability="continuous"
                    initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="der(y)" valueReference="5" causality="local"
                    variability="continuous" initial="calculated">
      <Real derivative="2"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="2"/>
      <Unknown index="5" dependencies="1 2"/>
    </Outputs>
    <Derivatives>
      <Unknown index="6" dependencies="1 2"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2" dependencies="4"/>
      <Unknown index="5" dependencies="1 4"/>
      <Unknown index="6" dependencies="1 3 4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
