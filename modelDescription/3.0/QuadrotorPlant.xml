<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="QuadrotorPlant" instantiationToken="{e10ec393-672e-e1e6-b43e-ebafae55e3cb}" description="Vertical dynamics of a quadrotor (Parrot Rolling Spider defaults): thrust in, altitude out, with rotor limits, ground contact and rotor energy" generationTool="fmu-plant 0.1.0 (fmi-slave)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="QuadrotorPlant" needsExecutionTool="false" canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" providesAdjointDerivatives="false" providesPerElementDependencies="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false" providesEvaluateDiscreteStates="false"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="J"/>
    <Unit name="N"/>
    <Unit name="W"/>
    <Unit name="kg"/>
    <Unit name="kg/m3"/>
    <Unit name="m"/>
    <Unit name="m/s"/>
    <Unit name="m/s2"/>
    <Unit name="rad/s"/>
    <Unit name="s"/>
  </UnitDefinitions>
  <TypeDefinitions>
    <Float64Type name="Dimensionless" unit="1"/>
    <Float64Type name="Energy" unit="J"/>
    <Float64Type name="Force" unit="N"/>
    <Float64Type name="Power" unit="W"/>
    <Float64Type name="Mass" unit="kg"/>
    <Float64Type name="Density" unit="kg/m3"/>
    <Float64Type name="Length" unit="m"/>
    <Float64Type name="Velocity" unit="m/s"/>
    <Float64Type name="Acceleration" unit="m/s2"/>
    <Float64Type name="AngularVelocity" unit="rad/s"/>
    <Float64Type name="Time" unit="s"/>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logEvents" description="State transitions of the FMI state machine"/>
    <Category name="logStatusDiscard" description="Calls that returned Discard"/>
    <Category name="logStatusError" description="Calls that returned Error"/>
    <Category name="logStatusFatal" description="Calls that returned Fatal"/>
    <Category name="logCalls" description="Every FMI call with its arguments"/>
    <Category name="logModel" description="What the model reports once during a step (status OK), e.g. an impossible landing"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="5.0" stepSize="0.005"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" description="Simulation time" causality="independent" variability="continuous" declaredType="Time"/>
    <Float64 name="thrust_cmd" valueReference="1" description="Commanded total thrust, held over each step and saturated to the rotors&apos; range" causality="input" variability="continuous" declaredType="Force" start="0.6670800000000001"/>
    <Float64 name="z" valueReference="2" description="Altitude above ground (up positive)" causality="output" variability="continuous" declaredType="Length"/>
    <Float64 name="vz" valueReference="3" description="Vertical velocity" causality="output" variability="continuous" declaredType="Velocity"/>
    <Float64 name="az" valueReference="4" description="Vertical acceleration (0 while resting on the ground); in the step that touched down, plus touchdown_speed / step size, the impact as a sampled accelerometer registers it" causality="output" variability="continuous" declaredType="Acceleration"/>
    <Float64 name="thrust" valueReference="5" description="Actual total thrust" causality="output" variability="continuous" declaredType="Force"/>
    <Float64 name="omega" valueReference="6" description="Rotor speed" causality="output" variability="continuous" declaredType="AngularVelocity"/>
    <Float64 name="power" valueReference="7" description="Rotor power (shaft power / eta)" causality="output" variability="continuous" declaredType="Power"/>
    <Float64 name="energy" valueReference="8" description="Energy drawn by the rotors since the start" causality="output" variability="continuous" declaredType="Energy"/>
    <Boolean name="on_ground" valueReference="9" description="Resting on the ground" causality="output" variability="discrete"/>
    <Float64 name="touchdown_speed" valueReference="10" description="Speed at the last touchdown (0 before any)" causality="output" variability="discrete" declaredType="Velocity"/>
    <Float64 name="z0" valueReference="20" description="Initial altitude" causality="parameter" variability="fixed" declaredType="Length" min="0.0" max="10000.0" start="2.0"/>
    <Float64 name="vz0" valueReference="21" description="Initial vertical velocity" causality="parameter" variability="fixed" declaredType="Velocity" min="-100.0" max="100.0" start="0.0"/>
    <Float64 name="T_max" valueReference="30" description="Largest total thrust n K_a omega_max^2" causality="calculatedParameter" variability="fixed" initial="calculated" declaredType="Force"/>
    <Float64 name="m" valueReference="100" description="Mass (Section 5)" causality="parameter" variability="fixed" declaredType="Mass" min="1e-6" max="10000.0" start="0.068"/>
    <Float64 name="g" valueReference="101" description="Gravitational acceleration" causality="parameter" variability="fixed" declaredType="Acceleration" min="0.01" max="100.0" start="9.81"/>
    <Float64 name="Ct" valueReference="102" description="Thrust coefficient C_t (eq 9)" causality="parameter" variability="fixed" declaredType="Dimensionless" min="1e-9" max="1.0" start="0.0107"/>
    <Float64 name="Cq" valueReference="103" description="Torque coefficient C_q (rotor power n C_q rho A r^3 omega^3)" causality="parameter" variability="fixed" declaredType="Dimensionless" min="0.0" max="1.0" start="0.0007826375278505369"/>
    <Float64 name="rho" valueReference="104" description="Air density (constant, eq 16)" causality="parameter" variability="fixed" declaredType="Density" min="0.01" max="10.0" start="1.184"/>
    <Float64 name="r" valueReference="105" description="Propeller radius" causality="parameter" variability="fixed" declaredType="Length" min="0.0001" max="10.0" start="0.033"/>
    <Float64 name="omega_max" valueReference="106" description="Largest rotor speed" causality="parameter" variability="fixed" declaredType="AngularVelocity" min="1.0" max="1000000.0" start="2630.67"/>
    <Float64 name="omega_min" valueReference="107" description="Smallest rotor speed (0: rotors can stop)" causality="parameter" variability="fixed" declaredType="AngularVelocity" min="0.0" max="1000000.0" start="0.0"/>
    <Int32 name="n_rotors" valueReference="108" description="Number of rotors" causality="parameter" variability="fixed" min="1" max="16" start="4"/>
    <Float64 name="eta" valueReference="109" description="Drive efficiency: electrical power = shaft power / eta" causality="parameter" variability="fixed" declaredType="Dimensionless" min="0.001" max="1.0" start="1.0"/>
    <Float64 name="tau_motor" valueReference="110" description="Motor time constant (0: static motor map)" causality="parameter" variability="fixed" declaredType="Time" min="0.0" max="10.0" start="0.0"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies=""/>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="4" dependencies=""/>
    <Output valueReference="5" dependencies=""/>
    <Output valueReference="6" dependencies=""/>
    <Output valueReference="7" dependencies=""/>
    <Output valueReference="8" dependencies=""/>
    <Output valueReference="9" dependencies=""/>
    <Output valueReference="10" dependencies=""/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="8"/>
    <InitialUnknown valueReference="9"/>
    <InitialUnknown valueReference="10"/>
    <InitialUnknown valueReference="30"/>
  </ModelStructure>
</fmiModelDescription>
