<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="LandingReference" instantiationToken="{ddfed263-9e00-4e2e-cd06-711123690485}" description="Optimal landing altitude profiles for a quadrotor (minimum time, minimum energy, velocity penalized, energy optimal; Parrot Rolling Spider defaults), open loop or replanned every step from the estimate" generationTool="fmu-reference 0.1.0 (fmi-slave)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="LandingReference" needsExecutionTool="false" canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" providesAdjointDerivatives="false" providesPerElementDependencies="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false" providesEvaluateDiscreteStates="false"/>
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
  <TypeDefinitions>
    <Float64Type name="Dimensionless" unit="1"/>
    <Float64Type name="Force" unit="N"/>
    <Float64Type name="Mass" unit="kg"/>
    <Float64Type name="Density" unit="kg/m3"/>
    <Float64Type name="Length" unit="m"/>
    <Float64Type name="Velocity" unit="m/s"/>
    <Float64Type name="Acceleration" unit="m/s2"/>
    <Float64Type name="AngularVelocity" unit="rad/s"/>
    <Float64Type name="Time" unit="s"/>
    <EnumerationType name="LandingProfile" description="Which optimal landing profile">
      <Item name="minimum_time" value="1" description="Bang-bang: free fall, then full thrust (Section 5, eqs 34-37)"/>
      <Item name="minimum_energy" value="2" description="False-zero profile, soft touchdown (Section 6, corrected)"/>
      <Item name="velocity_penalized" value="3" description="Finite-horizon velocity-penalized optimum (Section 7, corrected)"/>
      <Item name="velocity_penalized_paper" value="4" description="Eq 58 as printed (Table 1&apos;s row; not an optimum)"/>
      <Item name="energy_optimal" value="5" description="Minimum rotor energy (power c omega^3), Pontryagin&apos;s clipped rotor-speed ramp"/>
    </EnumerationType>
    <EnumerationType name="LandingGuidance" description="What the reference flies">
      <Item name="open_loop" value="1" description="The profile planned once for the vehicle parameters (the paper&apos;s reference)"/>
      <Item name="replan" value="2" description="Replanned every step from the estimate for the vehicle learned in flight, keeping thrust_reserve"/>
    </EnumerationType>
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
    <Float64 name="z_ref" valueReference="1" description="Altitude reference" causality="output" variability="continuous" declaredType="Length"/>
    <Float64 name="vz_ref" valueReference="2" description="Vertical velocity reference" causality="output" variability="continuous" declaredType="Velocity"/>
    <Float64 name="az_ref" valueReference="3" description="Vertical acceleration reference" causality="output" variability="continuous" declaredType="Acceleration"/>
    <Float64 name="thrust_ff" valueReference="4" description="Feedforward thrust m (az_ref + g)" causality="output" variability="continuous" declaredType="Force"/>
    <Boolean name="landed" valueReference="5" description="The descent is over (z_ref held at h_end, or descending at land_speed from it)" causality="output" variability="discrete"/>
    <Float64 name="z_est" valueReference="6" description="Estimated altitude (AltitudeSensing&apos;s z_est; replan)" causality="input" variability="continuous" declaredType="Length" start="2.0"/>
    <Float64 name="vz_est" valueReference="7" description="Estimated vertical velocity (AltitudeSensing&apos;s vz_est; replan)" causality="input" variability="continuous" declaredType="Velocity" start="0.0"/>
    <Float64 name="az_meas" valueReference="8" description="Measured vertical acceleration, delayed like the estimate (AltitudeSensing&apos;s az_imu; replan)" causality="input" variability="continuous" declaredType="Acceleration" start="0.0"/>
    <Float64 name="thrust_cmd" valueReference="9" description="The thrust command applied now (AltitudeController&apos;s thrust_cmd; replan)" causality="input" variability="continuous" declaredType="Force" start="0.6670800000000001"/>
    <Float64 name="hover_thrust" valueReference="10" description="The hover thrust learned in flight (replan; open_loop: m g)" causality="output" variability="discrete" declaredType="Force"/>
    <Float64 name="thrust_ceiling" valueReference="11" description="The thrust ceiling learned in flight (replan; open_loop: thrust_max)" causality="output" variability="discrete" declaredType="Force"/>
    <Boolean name="infeasible" valueReference="12" description="No landing is possible with the estimated thrust: braking at thrust_max (replan)" causality="output" variability="discrete"/>
    <Enumeration name="profile" valueReference="20" description="Which landing profile" causality="parameter" variability="fixed" declaredType="LandingProfile" start="1"/>
    <Float64 name="h_start" valueReference="21" description="Altitude before the descent" causality="parameter" variability="fixed" declaredType="Length" min="0.0" max="10000.0" start="2.0"/>
    <Float64 name="h_end" valueReference="22" description="Altitude after the descent (0: landing on the ground)" causality="parameter" variability="fixed" declaredType="Length" min="0.0" max="10000.0" start="0.0"/>
    <Float64 name="t_start" valueReference="23" description="Start of the descent; h_start is held before it" causality="parameter" variability="fixed" declaredType="Time" min="0.0" max="1000000.0" start="0.0"/>
    <Float64 name="beta" valueReference="24" description="Weight of the energy term (0: the profile&apos;s default)" causality="parameter" variability="fixed" declaredType="Dimensionless" min="0.0" max="1.0" start="0.0"/>
    <Float64 name="t_land" valueReference="25" description="Landing duration, velocity_penalized and energy_optimal (0: the optimum)" causality="parameter" variability="fixed" declaredType="Time" min="0.0" max="86400.0" start="0.0"/>
    <Float64 name="v_touchdown" valueReference="26" description="Largest touchdown speed, energy_optimal only (0: touch down at rest)" causality="parameter" variability="fixed" declaredType="Velocity" min="0.0" max="100.0" start="0.0"/>
    <Float64 name="land_speed" valueReference="35" description="After the descent, descend at this speed from h_end to the ground and below until the motors are cut (a landing; 0: hold h_end, the paper&apos;s hover)" causality="parameter" variability="fixed" declaredType="Velocity" min="0.0" max="1.0" start="0.0"/>
    <Enumeration name="guidance" valueReference="27" description="What the reference flies" causality="parameter" variability="fixed" declaredType="LandingGuidance" start="1"/>
    <Float64 name="thrust_reserve" valueReference="28" description="Share of the estimated thrust a replanned profile uses, the rest is the feedback&apos;s (0: the profile&apos;s default)" causality="parameter" variability="fixed" declaredType="Dimensionless" min="0.0" max="1.0" start="0.0"/>
    <Float64 name="thrust_max" valueReference="29" description="The most the altitude loop may command (replan; 0: 92 % of T_max, totalThrustMaxRelative)" causality="parameter" variability="fixed" declaredType="Force" min="0.0" max="1000000.0" start="0.0"/>
    <Int32 name="delay" valueReference="32" description="Periods the estimate and the accelerometer lag the plant (AltitudeSensing&apos;s delay; replan)" causality="parameter" variability="fixed" min="0" max="1000" start="1"/>
    <Float64 name="accel_noise" valueReference="33" description="Accelerometer noise per sample, the hover-thrust filter&apos;s R = accel_noise^2 (replan)" causality="parameter" variability="fixed" declaredType="Acceleration" min="0.001" max="100.0" start="0.273"/>
    <Float64 name="tau_max" valueReference="34" description="The slowest motor lag the thrust-ceiling learner allows for (replan)" causality="parameter" variability="fixed" declaredType="Time" min="0.0" max="1.0" start="0.03"/>
    <Float64 name="duration" valueReference="30" description="Duration of the descent" causality="calculatedParameter" variability="fixed" initial="calculated" declaredType="Time"/>
    <Float64 name="beta_used" valueReference="31" description="The beta in use (0 for minimum_time)" causality="calculatedParameter" variability="fixed" initial="calculated"/>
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
    <Output valueReference="1" dependencies=""/>
    <Output valueReference="2" dependencies=""/>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="4" dependencies=""/>
    <Output valueReference="5" dependencies=""/>
    <Output valueReference="10" dependencies=""/>
    <Output valueReference="11" dependencies=""/>
    <Output valueReference="12" dependencies=""/>
    <InitialUnknown valueReference="1"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="10"/>
    <InitialUnknown valueReference="11"/>
    <InitialUnknown valueReference="12"/>
    <InitialUnknown valueReference="30"/>
    <InitialUnknown valueReference="31"/>
  </ModelStructure>
</fmiModelDescription>
