<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="gearbox"
                     instantiationToken="{6f3b1c2e-blockc-gear3}"
                     description="A gearbox: Int32 and Boolean variables (blockc's tests)"
                     generationTool="blockc tests/fmus">
  <ModelExchange modelIdentifier="gear3"/>
  <CoSimulation modelIdentifier="gear3" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <Float64 name="time" valueReference="10" causality="independent" variability="continuous"/>
    <Float64 name="w_in" valueReference="0" causality="input" variability="continuous"
             start="0"/>
    <Float64 name="w_out" valueReference="1" causality="output" variability="continuous"/>
    <Float64 name="r1" valueReference="2" causality="parameter" variability="fixed" start="3.5"/>
    <Float64 name="q" valueReference="3" causality="parameter" variability="fixed" start="0.7"/>
    <Int32 name="gear" valueReference="4" causality="input" variability="discrete" start="0"/>
    <Int32 name="gear_seen" valueReference="5" causality="output" variability="discrete"/>
    <Int32 name="n_gears" valueReference="6" causality="parameter" variability="fixed"
           start="5"/>
    <Boolean name="clutch" valueReference="7" causality="input" variability="discrete"
             start="false"/>
    <Boolean name="engaged" valueReference="8" causality="output" variability="discrete"/>
    <Boolean name="direct" valueReference="9" causality="parameter" variability="fixed"
             start="false"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1" dependencies="0 4 7"/>
    <Output valueReference="5" dependencies="4"/>
    <Output valueReference="8" dependencies="4 7"/>
    <InitialUnknown valueReference="1" dependencies="0 2 3 4 6 7 9"/>
    <InitialUnknown valueReference="5" dependencies="4 6"/>
    <InitialUnknown valueReference="8" dependencies="4 6 7 9"/>
  </ModelStructure>
</fmiModelDescription>
