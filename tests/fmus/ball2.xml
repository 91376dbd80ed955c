<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="ball" guid="{6f3b1c2e-blockc-ball2}"
                     description="A bouncing ball, kicked at t_kick (blockc's tests)"
                     generationTool="blockc tests/fmus" numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="ball2"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="h" valueReference="0" causality="output" variability="continuous"
                    initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="der(h)" valueReference="1" causality="local"
                    variability="continuous" initial="calculated">
      <Real derivative="1" unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="v" valueReference="2" causality="output" variability="continuous"
                    initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="der(v)" valueReference="3" causality="local"
                    variability="continuous" initial="calculated">
      <Real derivative="3" unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="g" valueReference="4" causality="parameter" variability="fixed">
      <Real start="9.81" unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="e" valueReference="5" causality="parameter" variability="fixed">
      <Real start="0.8"/>
    </ScalarVariable>
    <ScalarVariable name="h0" valueReference="6" causality="parameter" variability="fixed">
      <Real start="1" unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="v0" valueReference="7" causality="parameter" variability="fixed">
      <Real start="0" unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="t_kick" valueReference="8" causality="parameter" variability="fixed">
      <Real start="0.75" unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="kick" valueReference="9" causality="parameter" variability="fixed">
      <Real start="3" unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="t_end" valueReference="10" causality="parameter" variability="fixed">
      <Real start="1e9" unit="s"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies="1"/>
      <Unknown index="3" dependencies="3"/>
    </Outputs>
    <Derivatives>
      <Unknown index="2" dependencies="3"/>
      <Unknown index="4" dependencies=""/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="1" dependencies="7"/>
      <Unknown index="2" dependencies="8"/>
      <Unknown index="3" dependencies="8"/>
      <Unknown index="4" dependencies="5"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
