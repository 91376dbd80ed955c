<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="gearbox" guid="{6f3b1c2e-blockc-gear2}"
                     description="A gearbox: integer and boolean variables (blockc's tests)"
                     generationTool="blockc tests/fmus" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="gear2"/>
  <CoSimulation modelIdentifier="gear2" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="w_in" valueReference="0" causality="input" variability="continuous">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="w_out" valueReference="1" causality="output" variability="continuous">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="r1" valueReference="2" causality="parameter" variability="fixed">
      <Real start="3.5"/>
    </ScalarVariable>
    <ScalarVariable name="q" valueReference="3" causality="parameter" variability="fixed">
      <Real start="0.7"/>
    </ScalarVariable>
    <ScalarVariable name="gear" valueReference="0" causality="input" variability="discrete">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="gear_seen" valueReference="1" causality="output"
                    variability="discrete">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="n_gears" valueReference="2" causality="parameter" variability="fixed">
      <Integer start="5"/>
    </ScalarVariable>
    <ScalarVariable name="clutch" valueReference="0" causality="input" variability="discrete">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="engaged" valueReference="1" causality="output" variability="discrete">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="direct" valueReference="2" causality="parameter" variability="fixed">
      <Boolean start="false"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="1 5 8"/>
      <Unknown index="6" dependencies="5"/>
      <Unknown index="9" dependencies="5 8"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="1 3 4 5 7 8 10"/>
      <Unknown index="6" dependencies="5 7"/>
      <Unknown index="9" dependencies="5 7 8 10"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
