<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="ball"
                     instantiationToken="{6f3b1c2e-blockc-ball3}"
                     description="A bouncing ball, kicked at t_kick (blockc's tests)"
                     generationTool="blockc tests/fmus">
  <ModelExchange modelIdentifier="ball3"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.001"/>
  <ModelVariables>
    <Float64 name="time" valueReference="11" causality="independent" variability="continuous"/>
    <Float64 name="h" valueReference="0" causality="output" variability="continuous"
             initial="calculated" unit="m"/>
    <Float64 name="der(h)" valueReference="1" causality="local" variability="continuous"
             initial="calculated" derivative="0" unit="m/s"/>
    <Float64 name="v" valueReference="2" causality="output" variability="continuous"
             initial="calculated" unit="m/s"/>
    <Float64 name="der(v)" valueReference="3" causality="local" variability="continuous"
             initial="calculated" derivative="2" unit="m/s2"/>
    <Float64 name="g" valueReference="4" causality="parameter" variability="fixed" start="9.81"
             unit="m/s2"/>
    <Float64 name="e" valueReference="5" causality="parameter" variability="fixed" start="0.8"/>
    <Float64 name="h0" valueReference="6" causality="parameter" variability="fixed" start="1"
             unit="m"/>
    <Float64 name="v0" valueReference="7" causality="parameter" variability="fixed" start="0"
             unit="m/s"/>
    <Float64 name="t_kick" valueReference="8" causality="parameter" variability="fixed"
             start="0.75" unit="s"/>
    <Float64 name="kick" valueReference="9" causality="parameter" variability="fixed" start="3"
             unit="m/s"/>
    <Float64 name="t_end" valueReference="10" causality="parameter" variability="fixed"
             start="1e9" unit="s"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0" dependencies="0"/>
    <Output valueReference="2" dependencies="2"/>
    <ContinuousStateDerivative valueReference="1" dependencies="2"/>
    <ContinuousStateDerivative valueReference="3" dependencies=""/>
    <InitialUnknown valueReference="0" dependencies="6"/>
    <InitialUnknown valueReference="1" dependencies="7"/>
    <InitialUnknown valueReference="2" dependencies="7"/>
    <InitialUnknown valueReference="3" dependencies="4"/>
    <EventIndicator valueReference="0"/>
  </ModelStructure>
</fmiModelDescription>
