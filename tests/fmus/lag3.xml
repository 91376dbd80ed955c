<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="lag"
                     instantiationToken="{6f3b1c2e-blockc-lag3}"
                     description="A first-order lag, dy/dt = (u - y) / T (blockc's tests)"
                     generationTool="blockc tests/fmus">
  <ModelExchange modelIdentifier="lag3" needsCompletedIntegratorStep="false"/>
  <CoSimulation modelIdentifier="lag3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <Float64 name="time" valueReference="4" causality="independent" variability="continuous"/>
    <Float64 name="u" valueReference="0" causality="input" variability="continuous" start="1"/>
    <Float64 name="y" valueReference="1" causality="output" variability="continuous"
             initial="calculated"/>
    <Float64 name="T" valueReference="2" causality="parameter" variability="fixed" start="0.1"
             unit="s"/>
    <Float64 name="y0" valueReference="3" causality="parameter" variability="fixed" start="0"/>
    <Float64 name="e" valueReference="5" causality="output" variability="continuous"
             initial="calculated"/>
    <Float64 name="der(y)" valueReference="6" causality="local" variability="continuous"
             initial="calculated" derivative="1"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1" dependencies="1"/>
    <Output valueReference="5" dependencies="0 1"/>
    <ContinuousStateDerivative valueReference="6" dependencies="0 1"/>
    <InitialUnknown valueReference="1" dependencies="3"/>
    <InitialUnknown valueReference="5" dependencies="0 3"/>
    <InitialUnknown valueReference="6" dependencies="0 2 3"/>
  </ModelStructure>
</fmiModelDescription>
