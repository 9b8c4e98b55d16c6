<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="AltitudeSensing" instantiationToken="{cf317987-7998-a4a4-0bc7-7feb00d610aa}" description="Altitude sensing of a Parrot Rolling Spider: sonar (noise, 0.44 m floor), z accelerometer, one-sample sensor delay and the support package&apos;s Kalman filter on [z, vz]" generationTool="fmu-sensing 0.1.0 (fmi-slave)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="AltitudeSensing" needsExecutionTool="false" canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" providesAdjointDerivatives="false" providesPerElementDependencies="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false" providesEvaluateDiscreteStates="false"/>
  <UnitDefinitions>
    <Unit name="m"/>
    <Unit name="m/s"/>
    <Unit name="m/s(1/2)"/>
    <Unit name="m/s2"/>
    <Unit name="m2"/>
    <Unit name="m2/s2"/>
    <Unit name="s"/>
  </UnitDefinitions>
  <TypeDefinitions>
    <Float64Type name="Length" unit="m"/>
    <Float64Type name="Velocity" unit="m/s"/>
    <Float64Type name="Unit_m_per_s_1_per_2_" unit="m/s(1/2)"/>
    <Float64Type name="Acceleration" unit="m/s2"/>
    <Float64Type name="Unit_m2" unit="m2"/>
    <Float64Type name="Unit_m2_per_s2" unit="m2/s2"/>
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
    <Float64 name="z" valueReference="1" description="True altitude (from QuadrotorPlant)" causality="input" variability="continuous" declaredType="Length" start="2.0"/>
    <Float64 name="vz" valueReference="2" description="True vertical velocity (from QuadrotorPlant; initial state only)" causality="input" variability="continuous" declaredType="Velocity" start="0.0"/>
    <Float64 name="az" valueReference="3" description="True vertical acceleration (from QuadrotorPlant)" causality="input" variability="continuous" declaredType="Acceleration" start="0.0"/>
    <Float64 name="z_sonar" valueReference="4" description="Sonar reading, delay samples old (noise, floored at sonar_min)" causality="output" variability="discrete" declaredType="Length"/>
    <Float64 name="az_imu" valueReference="5" description="Accelerometer reading, delay samples old" causality="output" variability="discrete" declaredType="Acceleration"/>
    <Float64 name="z_est" valueReference="6" description="Kalman estimate of the altitude" causality="output" variability="discrete" declaredType="Length"/>
    <Float64 name="vz_est" valueReference="7" description="Kalman estimate of the vertical velocity" causality="output" variability="discrete" declaredType="Velocity"/>
    <Float64 name="z_baro" valueReference="8" description="Barometer reading, delay samples old (noise and drift)" causality="output" variability="discrete" declaredType="Length"/>
    <Float64 name="baro_bias" valueReference="9" description="Estimate of the barometer&apos;s offset (learnt while the sonar is fused, subtracted when the barometer is)" causality="output" variability="discrete" declaredType="Length"/>
    <Boolean name="sonar_used" valueReference="10" description="The sample&apos;s sonar reading was fused (above its floor and within the gate)" causality="output" variability="discrete"/>
    <Boolean name="baro_used" valueReference="11" description="The sample&apos;s barometer reading was fused (the sonar on its floor, the barometer within its gate)" causality="output" variability="discrete"/>
    <Float64 name="sample_time" valueReference="20" description="Sample period of sensors and estimator; every step must be this long (Parrot: 0.005 s)" causality="parameter" variability="fixed" declaredType="Time" min="1e-6" max="1.0" start="0.005"/>
    <Float64 name="sonar_noise" valueReference="21" description="Standard deviation of the sonar noise (our choice, 0.02 m: no source gives one)" causality="parameter" variability="fixed" declaredType="Length" min="0.0" max="10.0" start="0.02"/>
    <Float64 name="sonar_min" valueReference="22" description="Lowest sonar reading (Sensors.altSensorMin = 0.44 m)" causality="parameter" variability="fixed" declaredType="Length" min="0.0" max="100.0" start="0.44"/>
    <Float64 name="accel_noise" valueReference="23" description="Standard deviation of the z accelerometer noise per sample (sensorsVars.m: 0.273 m/s2 at 200 Hz)" causality="parameter" variability="fixed" declaredType="Acceleration" min="0.0" max="100.0" start="0.273"/>
    <Int32 name="delay" valueReference="24" description="Sensor delay in samples (Sensors.sensorDelay = 1)" causality="parameter" variability="fixed" min="1" max="1000" start="1"/>
    <Float64 name="kf_q" valueReference="25" description="Kalman process noise on the velocity (Estimator.alt.kf.Q = 0.0005)" causality="parameter" variability="fixed" declaredType="Unit_m2_per_s2" min="0.0" max="1000.0" start="0.0005"/>
    <Float64 name="kf_r" valueReference="26" description="Kalman measurement noise of the sonar (Estimator.alt.kf.R = 0.1)" causality="parameter" variability="fixed" declaredType="Unit_m2" min="1e-12" max="1000.0" start="0.1"/>
    <Float64 name="outlier_max" valueReference="27" description="Sonar readings further than this from the prediction are rejected (deltaSonarToCurrentMax = 0.3 m)" causality="parameter" variability="fixed" declaredType="Length" min="1e-9" max="1000.0" start="0.3"/>
    <Int32 name="seed" valueReference="28" description="Seed of the noise (ChaCha8): the same seed gives the same noise everywhere" causality="parameter" variability="fixed" min="0" max="2147483647" start="0"/>
    <Boolean name="noise" valueReference="29" description="Noise on (true) or exact readings (false)" causality="parameter" variability="fixed" start="true"/>
    <Float64 name="baro_noise" valueReference="30" description="Standard deviation of the barometer&apos;s white noise per sample (stand-in 0.23 m: MS5611 0.027 mbar at about 8.4 m/hPa)" causality="parameter" variability="fixed" declaredType="Length" min="0.0" max="100.0" start="0.23"/>
    <Float64 name="baro_drift" valueReference="31" description="Intensity of the barometer&apos;s random-walk drift in m/sqrt(s) (our choice, 0.01)" causality="parameter" variability="fixed" declaredType="Unit_m_per_s_1_per_2_" min="0.0" max="10.0" start="0.01"/>
    <Float64 name="baro_kf_r" valueReference="32" description="Kalman measurement noise of the bias-corrected barometer (50 m2, chosen by measurement: docs/landing.md)" causality="parameter" variability="fixed" declaredType="Unit_m2" min="1e-12" max="1000.0" start="50.0"/>
    <Float64 name="baro_bias_time" valueReference="33" description="Time constant of the low-pass estimating the barometer&apos;s offset while the sonar is fused (our choice, 1.5 s)" causality="parameter" variability="fixed" declaredType="Time" min="1e-9" max="10000.0" start="1.5"/>
    <Float64 name="baro_outlier_max" valueReference="34" description="Barometer readings further than this from the prediction are rejected (our choice, 1 m)" causality="parameter" variability="fixed" declaredType="Length" min="1e-9" max="1000.0" start="1.0"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="4" dependencies=""/>
    <Output valueReference="5" dependencies=""/>
    <Output valueReference="6" dependencies=""/>
    <Output valueReference="7" dependencies=""/>
    <Output valueReference="8" dependencies=""/>
    <Output valueReference="9" dependencies=""/>
    <Output valueReference="10" dependencies=""/>
    <Output valueReference="11" dependencies=""/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="8"/>
    <InitialUnknown valueReference="9"/>
    <InitialUnknown valueReference="10"/>
    <InitialUnknown valueReference="11"/>
  </ModelStructure>
</fmiModelDescription>
