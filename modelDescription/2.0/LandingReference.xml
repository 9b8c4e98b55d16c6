<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="LandingReference" guid="{0985916d-30b2-5175-e737-950c2754842e}" description="Optimal landing altitude profiles for a quadrotor (minimum time, minimum energy, velocity penalized, energy optimal; Parrot Rolling Spider defaults), open loop or replanned every step from the estimate" generationTool="fmu-reference 0.1.0 (fmi-slave)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="LandingReference" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="N"/>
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
    <ScalarVariable name="z_ref" valueReference="1" description="Altitude reference" causality="output" variability="continuous">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index="3" -->
    <ScalarVariable name="vz_ref" valueReference="2" description="Vertical velocity reference" causality="output" variability="continuous">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- index="4" -->
    <ScalarVariable name="az_ref" valueReference="3" description="Vertical acceleration reference" causality="output" variability="continuous">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- index="5" -->
    <ScalarVariable name="thrust_ff" valueReference="4" description="Feedforward thrust m (az_ref + g)" causality="output" variability="continuous">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index="6" -->
    <ScalarVariable name="landed" valueReference="5" description="The descent is over (z_ref held at h_end, or descending at land_speed from it)" causality="output" variability="discrete">
      <Boolean/>
    </ScalarVariable>
    <!-- index="7" -->
    <ScalarVariable name="z_est" valueReference="6" description="Estimated altitude (AltitudeSensing&apos;s z_est; replan)" causality="input" variability="continuous">
      <Real unit="m" start="2.0"/>
    </ScalarVariable>
    <!-- index="8" -->
    <ScalarVariable name="vz_est" valueReference="7" description="Estimated vertical velocity (AltitudeSensing&apos;s vz_est; replan)" causality="input" variability="continuous">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <!-- index="9" -->
    <ScalarVariable name="az_meas" valueReference="8" description="Measured vertical acceleration, delayed like the estimate (AltitudeSensing&apos;s az_imu; replan)" causality="input" variability="continuous">
      <Real unit="m/s2" start="0.0"/>
    </ScalarVariable>
    <!-- index="10" -->
    <ScalarVariable name="thrust_cmd" valueReference="9" description="The thrust command applied now (AltitudeController&apos;s thrust_cmd; replan)" causality="input" variability="continuous">
      <Real unit="N" start="0.6670800000000001"/>
    </ScalarVariable>
    <!-- index="11" -->
    <ScalarVariable name="hover_thrust" valueReference="10" description="The hover thrust learned in flight (replan; open_loop: m g)" causality="output" variability="discrete">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index="12" -->
    <ScalarVariable name="thrust_ceiling" valueReference="11" description="The thrust ceiling learned in flight (replan; open_loop: thrust_max)" causality="output" variability="discrete">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index="13" -->
    <ScalarVariable name="infeasible" valueReference="12" description="No landing is possible with the estimated thrust: braking at thrust_max (replan)" causality="output" variability="discrete">
      <Boolean/>
    </ScalarVariable>
    <!-- index="14" -->
    <ScalarVariable name="profile" valueReference="20" description="Which landing profile (1 = minimum_time, 2 = minimum_energy, 3 = velocity_penalized, 4 = velocity_penalized_paper, 5 = energy_optimal)" causality="parameter" variability="fixed">
      <Integer min="1" max="5" start="1"/>
    </ScalarVariable>
    <!-- index="15" -->
    <ScalarVariable name="h_start" valueReference="21" description="Altitude before the descent" causality="parameter" variability="fixed">
      <Real unit="m" min="0.0" max="10000.0" start="2.0"/>
    </ScalarVariable>
    <!-- index="16" -->
    <ScalarVariable name="h_end" valueReference="22" description="Altitude after the descent (0: landing on the ground)" causality="parameter" variability="fixed">
      <Real unit="m" min="0.0" max="10000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index="17" -->
    <ScalarVariable name="t_start" valueReference="23" description="Start of the descent; h_start is held before it" causality="parameter" variability="fixed">
      <Real unit="s" min="0.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index="18" -->
    <ScalarVariable name="beta" valueReference="24" description="Weight of the energy term (0: the profile&apos;s default)" causality="parameter" variability="fixed">
      <Real unit="1" min="0.0" max="1.0" start="0.0"/>
    </ScalarVariable>
    <!-- index="19" -->
    <ScalarVariable name="t_land" valueReference="25" description="Landing duration, velocity_penalized and energy_optimal (0: the optimum)" causality="parameter" variability="fixed">
      <Real unit="s" min="0.0" max="86400.0" start="0.0"/>
    </ScalarVariable>
    <!-- index="20" -->
    <ScalarVariable name="v_touchdown" valueReference="26" description="Largest touchdown speed, energy_optimal only (0: touch down at rest)" causality="parameter" variability="fixed">
      <Real unit="m/s" min="0.0" max="100.0" start="0.0"/>
    </ScalarVariable>
    <!-- index="21" -->
    <ScalarVariable name="land_speed" valueReference="35" description="After the descent, descend at this speed from h_end to the ground and below until the motors are cut (a landing; 0: hold h_end, the paper&apos;s hover)" causality="parameter" variability="fixed">
      <Real unit="m/s" min="0.0" max="1.0" start="0.0"/>
    </ScalarVariable>
    <!-- index="22" -->
    <ScalarVariable name="guidance" valueReference="27" description="What the reference flies (1 = open_loop, 2 = replan)" causality="parameter" variability="fixed">
      <Integer min="1" max="2" start="1"/>
    </ScalarVariable>
    <!-- index="23" -->
    <ScalarVariable name="thrust_reserve" valueReference="28" description="Share of the estimated thrust a replanned profile uses, the rest is the feedback&apos;s (0: the profile&apos;s default)" causality="parameter" variability="fixed">
      <Real unit="1" min="0.0" max="1.0" start="0.0"/>
    </ScalarVariable>
    <!-- index="24" -->
    <ScalarVariable name="thrust_max" valueReference="29" description="The most the altitude loop may command (replan; 0: 92 % of T_max, totalThrustMaxRelative)" causality="parameter" variability="fixed">
      <Real unit="N" min="0.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index="25" -->
    <ScalarVariable name="delay" valueReference="32" description="Periods the estimate and the accelerometer lag the plant (AltitudeSensing&apos;s delay; replan)" causality="parameter" variability="fixed">
      <Integer min="0" max="1000" start="1"/>
    </ScalarVariable>
    <!-- index="26" -->
    <ScalarVariable name="accel_noise" valueReference="33" description="Accelerometer noise per sample, the hover-thrust filter&apos;s R = accel_noise^2 (replan)" causality="parameter" variability="fixed">
      <Real unit="m/s2" min="0.001" max="100.0" start="0.273"/>
    </ScalarVariable>
    <!-- index="27" -->
    <ScalarVariable name="tau_max" valueReference="34" description="The slowest motor lag the thrust-ceiling learner allows for (replan)" causality="parameter" variability="fixed">
      <Real unit="s" min="0.0" max="1.0" start="0.03"/>
    </ScalarVariable>
    <!-- index="28" -->
    <ScalarVariable name="duration" valueReference="30" description="Duration of the descent" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index="29" -->
    <ScalarVariable name="beta_used" valueReference="31" description="The beta in use (0 for minimum_time)" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- index="30" -->
    <ScalarVariable name="m" valueReference="100" description="Mass (Section 5)" causality="parameter" variability="fixed">
      <Real unit="kg" min="1e-6" max="10000.0" start="0.068"/>
    </ScalarVariable>
    <!-- index="31" -->
    <ScalarVariable name="g" valueReference="101" description="Gravitational acceleration" causality="parameter" variability="fixed">
      <Real unit="m/s2" min="0.01" max="100.0" start="9.81"/>
    </ScalarVariable>
    <!-- index="32" -->
    <ScalarVariable name="Ct" valueReference="102" description="Thrust coefficient C_t (eq 9)" causality="parameter" variability="fixed">
      <Real unit="1" min="1e-9" max="1.0" start="0.0107"/>
    </ScalarVariable>
    <!-- index="33" -->
    <ScalarVariable name="Cq" valueReference="103" description="Torque coefficient C_q (rotor power n C_q rho A r^3 omega^3)" causality="parameter" variability="fixed">
      <Real unit="1" min="0.0" max="1.0" start="0.0007826375278505369"/>
    </ScalarVariable>
    <!-- index="34" -->
    <ScalarVariable name="rho" valueReference="104" description="Air density (constant, eq 16)" causality="parameter" variability="fixed">
      <Real unit="kg/m3" min="0.01" max="10.0" start="1.184"/>
    </ScalarVariable>
    <!-- index="35" -->
    <ScalarVariable name="r" valueReference="105" description="Propeller radius" causality="parameter" variability="fixed">
      <Real unit="m" min="0.0001" max="10.0" start="0.033"/>
    </ScalarVariable>
    <!-- index="36" -->
    <ScalarVariable name="omega_max" valueReference="106" description="Largest rotor speed" causality="parameter" variability="fixed">
      <Real unit="rad/s" min="1.0" max="1000000.0" start="2630.67"/>
    </ScalarVariable>
    <!-- index="37" -->
    <ScalarVariable name="omega_min" valueReference="107" description="Smallest rotor speed (0: rotors can stop)" causality="parameter" variability="fixed">
      <Real unit="rad/s" min="0.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index="38" -->
    <ScalarVariable name="n_rotors" valueReference="108" description="Number of rotors" causality="parameter" variability="fixed">
      <Integer min="1" max="16" start="4"/>
    </ScalarVariable>
    <!-- index="39" -->
    <ScalarVariable name="eta" valueReference="109" description="Drive efficiency: electrical power = shaft power / eta" causality="parameter" variability="fixed">
      <Real unit="1" min="0.001" max="1.0" start="1.0"/>
    </ScalarVariable>
    <!-- index="40" -->
    <ScalarVariable name="tau_motor" valueReference="110" description="Motor time constant (0: static motor map)" causality="parameter" variability="fixed">
      <Real unit="s" min="0.0" max="10.0" start="0.0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
