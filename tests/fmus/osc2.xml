<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="oscillator" guid="{6f3b1c2e-blockc-osc2}"
                     description="A mass-spring-damper, m x'' + c x' + k x = f (blockc's tests)"
                     generationTool="blockc tests/fmus" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="osc2" completedIntegratorStepNotNeeded="true"/>
  <CoSimulation modelIdentifier="osc2" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="f" valueReference="0" causality="input" variability="continuous">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="output" variability="continuous"
                    initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="v" valueReference="2" causality="output" variability="continuous"
                    initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="k" valueReference="3" causality="parameter" variability="fixed">
      <Real start="40"/>
    </ScalarVariable>
    <ScalarVariable name="c" valueReference="4" causality="parameter" variability="fixed">
      <Real start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="m" valueReference="5" causality="parameter" variability="fixed">
      <Real start="1"/>
    </ScalarVariable>
    <ScalarVariable name="x0" valueReference="6" causality="parameter" variability="fixed">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="7" causality="local"
                    variability="continuous" initial="calculated">
      <Real derivative="2"/>
    </ScalarVariable>
    <ScalarVariable name="der(v)" valueReference="8" causality="local"
                    variability="continuous" initial="calculated">
      <Real derivative="3"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="2"/>
      <Unknown index="3" dependencies="3"/>
    </Outputs>
    <Derivatives>
      <Unknown index="8" dependencies="3"/>
      <Unknown index="9" dependencies="1 2 3"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2" dependencies="7"/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies="1 4 5 6 7"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
