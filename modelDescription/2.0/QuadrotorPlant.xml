<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="QuadrotorPlant" guid="{bbfc878b-6bc7-ab32-3245-bf60bd82d759}" description="Vertical dynamics of a quadrotor (Parrot Rolling Spider defaults): thrust in, altitude out, with rotor limits, ground contact and rotor energy" generationTool="fmu-plant 0.1.0 (fmi-slave)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="QuadrotorPlant" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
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
    <!-- index="1" -->
    <ScalarVariable name="time" valueReference="0" description="Simulation time" causality="independent" variability="continuous">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index="2" -->
    <ScalarVariable name="thrust_cmd" valueReference="1" description="Commanded total thrust, held over each step and saturated to the rotors&apos; range" causality="input" variability="continuous">
      <Real unit="N" start="0.6670800000000001"/>
    </ScalarVariable>
    <!-- index="3" -->
    <ScalarVariable name="z" valueReference="2" description="Altitude above ground (up positive)" causality="output" variability="continuous">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index="4" -->
    <ScalarVariable name="vz" valueReference="3" description="Vertical velocity" causality="output" variability="continuous">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- index="5" -->
    <ScalarVariable name="az" valueReference="4" description="Vertical acceleration (0 while resting on the ground); in the step that touched down, plus touchdown_speed / step size, the impact as a sampled accelerometer registers it" causality="output" variability="continuous">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- index="6" -->
    <ScalarVariable name="thrust" valueReference="5" description="Actual total thrust" causality="output" variability="continuous">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index="7" -->
    <ScalarVariable name="omega" valueReference="6" description="Rotor speed" causality="output" variability="continuous">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index="8" -->
    <ScalarVariable name="power" valueReference="7" description="Rotor power (shaft power / eta)" causality="output" variability="continuous">
      <Real unit="W"/>
    </ScalarVariable>
    <!-- index="9" -->
    <ScalarVariable name="energy" valueReference="8" description="Energy drawn by the rotors since the start" causality="output" variability="continuous">
      <Real unit="J"/>
    </ScalarVariable>
    <!-- index="10" -->
    <ScalarVariable name="on_ground" valueReference="9" description="Resting on the ground" causality="output" variability="discrete">
      <Boolean/>
    </ScalarVariable>
    <!-- index="11" -->
    <ScalarVariable name="touchdown_speed" valueReference="10" description="Speed at the last touchdown (0 before any)" causality="output" variability="discrete">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- index="12" -->
    <ScalarVariable name="z0" valueReference="20" description="Initial altitude" causality="parameter" variability="fixed">
      <Real unit="m" min="0.0" max="10000.0" start="2.0"/>
    </ScalarVariable>
    <!-- index="13" -->
    <ScalarVariable name="vz0" valueReference="21" description="Initial vertical velocity" causality="parameter" variability="fixed">
      <Real unit="m/s" min="-100.0" max="100.0" start="0.0"/>
    </ScalarVariable>
    <!-- index="14" -->
    <ScalarVariable name="T_max" valueReference="30" description="Largest total thrust n K_a omega_max^2" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index="15" -->
    <ScalarVariable name="m" valueReference="100" description="Mass (Section 5)" causality="parameter" variability="fixed">
      <Real unit="kg" min="1e-6" max="10000.0" start="0.068"/>
    </ScalarVariable>
    <!-- index="16" -->
    <ScalarVariable name="g" valueReference="101" description="Gravitational acceleration" causality="parameter" variability="fixed">
      <Real unit="m/s2" min="0.01" max="100.0" start="9.81"/>
    </ScalarVariable>
    <!-- index="17" -->
    <ScalarVariable name="Ct" valueReference="102" description="Thrust coefficient C_t (eq 9)" causality="parameter" variability="fixed">
      <Real unit="1" min="1e-9" max="1.0" start="0.0107"/>
    </ScalarVariable>
    <!-- index="18" -->
    <ScalarVariable name="Cq" valueReference="103" description="Torque coefficient C_q (rotor power n C_q rho A r^3 omega^3)" causality="parameter" variability="fixed">
      <Real unit="1" min="0.0" max="1.0" start="0.0007826375278505369"/>
    </ScalarVariable>
    <!-- index="19" -->
    <ScalarVariable name="rho" valueReference="104" description="Air density (constant, eq 16)" causality="parameter" variability="fixed">
      <Real unit="kg/m3" min="0.01" max="10.0" start="1.184"/>
    </ScalarVariable>
    <!-- index="20" -->
    <ScalarVariable name="r" valueReference="105" description="Propeller radius" causality="parameter" variability="fixed">
      <Real unit="m" min="0.0001" max="10.0" start="0.033"/>
    </ScalarVariable>
    <!-- index="21" -->
    <ScalarVariable name="omega_max" valueReference="106" description="Largest rotor speed" causality="parameter" variability="fixed">
      <Real unit="rad/s" min="1.0" max="1000000.0" start="2630.67"/>
    </ScalarVariable>
    <!-- index="22" -->
    <ScalarVariable name="omega_min" valueReference="107" description="Smallest rotor speed (0: rotors can stop)" causality="parameter" variability="fixed">
      <Real unit="rad/s" min="0.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index="23" -->
    <ScalarVariable name="n_rotors" valueReference="108" description="Number of rotors" causality="parameter" variability="fixed">
      <Integer min="1" max="16" start="4"/>
    </ScalarVariable>
    <!-- index="24" -->
    <ScalarVariable name="eta" valueReference="109" description="Drive efficiency: electrical power = shaft power / eta" causality="parameter" variability="fixed">
      <Real unit="1" min="0.001" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- index="25" -->
    <ScalarVariable name="tau_motor" valueReference="110" description="Motor time constant (0: static motor map)" causality="parameter" variability="fixed">
      <Real unit="s" min="0.0" max="10.0" start="0.0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="14"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
