<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="AltitudeSensing" guid="{53237c2b-0033-7c71-3842-6522e3e4dc2b}" description="Altitude sensing of a Parrot Rolling Spider: sonar (noise, 0.44 m floor), z accelerometer, one-sample sensor delay and the support package&apos;s Kalman filter on [z, vz]" generationTool="fmu-sensing 0.1.0 (fmi-slave)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="AltitudeSensing" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="m"/>
    <Unit name="m/s"/>
    <Unit name="m/s(1/2)"/>
    <Unit name="m/s2"/>
    <Unit name="m2"/>
    <Unit name="m2/s2"/>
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
    <ScalarVariable name="z" valueReference="1" description="True altitude (from QuadrotorPlant)" causality="input" variability="continuous">
      <Real unit="m" start="2.0"/>
    </ScalarVariable>
    <!-- index="3" -->
    <ScalarVariable name="vz" valueReference="2" description="True vertical velocity (from QuadrotorPlant; initial state only)" causality="input" variability="continuous">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <!-- index="4" -->
    <ScalarVariable name="az" valueReference="3" description="True vertical acceleration (from QuadrotorPlant)" causality="input" variability="continuous">
      <Real unit="m/s2" start="0.0"/>
    </ScalarVariable>
    <!-- index="5" -->
    <ScalarVariable name="z_sonar" valueReference="4" description="Sonar reading, delay samples old (noise, floored at sonar_min)" causality="output" variability="discrete">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index="6" -->
    <ScalarVariable name="az_imu" valueReference="5" description="Accelerometer reading, delay samples old" causality="output" variability="discrete">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- index="7" -->
    <ScalarVariable name="z_est" valueReference="6" description="Kalman estimate of the altitude" causality="output" variability="discrete">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index="8" -->
    <ScalarVariable name="vz_est" valueReference="7" description="Kalman estimate of the vertical velocity" causality="output" variability="discrete">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- index="9" -->
    <ScalarVariable name="z_baro" valueReference="8" description="Barometer reading, delay samples old (noise and drift)" causality="output" variability="discrete">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index="10" -->
    <ScalarVariable name="baro_bias" valueReference="9" description="Estimate of the barometer&apos;s offset (learnt while the sonar is fused, subtracted when the barometer is)" causality="output" variability="discrete">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index="11" -->
    <ScalarVariable name="sonar_used" valueReference="10" description="The sample&apos;s sonar reading was fused (above its floor and within the gate)" causality="output" variability="discrete">
      <Boolean/>
    </ScalarVariable>
    <!-- index="12" -->
    <ScalarVariable name="baro_used" valueReference="11" description="The sample&apos;s barometer reading was fused (the sonar on its floor, the barometer within its gate)" causality="output" variability="discrete">
      <Boolean/>
    </ScalarVariable>
    <!-- index="13" -->
    <ScalarVariable name="sample_time" valueReference="20" description="Sample period of sensors and estimator; every step must be this long (Parrot: 0.005 s)" causality="parameter" variability="fixed">
      <Real unit="s" min="1e-6" max="1.0" start="0.005"/>
    </ScalarVariable>
    <!-- index="14" -->
    <ScalarVariable name="sonar_noise" valueReference="21" description="Standard deviation of the sonar noise (our choice, 0.02 m: no source gives one)" causality="parameter" variability="fixed">
      <Real unit="m" min="0.0" max="10.0" start="0.02"/>
    </ScalarVariable>
    <!-- index="15" -->
    <ScalarVariable name="sonar_min" valueReference="22" description="Lowest sonar reading (Sensors.altSensorMin = 0.44 m)" causality="parameter" variability="fixed">
      <Real unit="m" min="0.0" max="100.0" start="0.44"/>
    </ScalarVariable>
    <!-- index="16" -->
    <ScalarVariable name="accel_noise" valueReference="23" description="Standard deviation of the z accelerometer noise per sample (sensorsVars.m: 0.273 m/s2 at 200 Hz)" causality="parameter" variability="fixed">
      <Real unit="m/s2" min="0.0" max="100.0" start="0.273"/>
    </ScalarVariable>
    <!-- index="17" -->
    <ScalarVariable name="delay" valueReference="24" description="Sensor delay in samples (Sensors.sensorDelay = 1)" causality="parameter" variability="fixed">
      <Integer min="1" max="1000" start="1"/>
    </ScalarVariable>
    <!-- index="18" -->
    <ScalarVariable name="kf_q" valueReference="25" description="Kalman process noise on the velocity (Estimator.alt.kf.Q = 0.0005)" causality="parameter" variability="fixed">
      <Real unit="m2/s2" min="0.0" max="1000.0" start="0.0005"/>
    </ScalarVariable>
    <!-- index="19" -->
    <ScalarVariable name="kf_r" valueReference="26" description="Kalman measurement noise of the sonar (Estimator.alt.kf.R = 0.1)" causality="parameter" variability="fixed">
      <Real unit="m2" min="1e-12" max="1000.0" start="0.1"/>
    </ScalarVariable>
    <!-- index="20" -->
    <ScalarVariable name="outlier_max" valueReference="27" description="Sonar readings further than this from the prediction are rejected (deltaSonarToCurrentMax = 0.3 m)" causality="parameter" variability="fixed">
      <Real unit="m" min="1e-9" max="1000.0" start="0.3"/>
    </ScalarVariable>
    <!-- index="21" -->
    <ScalarVariable name="seed" valueReference="28" description="Seed of the noise (ChaCha8): the same seed gives the same noise everywhere" causality="parameter" variability="fixed">
      <Integer min="0" max="2147483647" start="0"/>
    </ScalarVariable>
    <!-- index="22" -->
    <ScalarVariable name="noise" valueReference="29" description="Noise on (true) or exact readings (false)" causality="parameter" variability="fixed">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- index="23" -->
    <ScalarVariable name="baro_noise" valueReference="30" description="Standard deviation of the barometer&apos;s white noise per sample (stand-in 0.23 m: MS5611 0.027 mbar at about 8.4 m/hPa)" causality="parameter" variability="fixed">
      <Real unit="m" min="0.0" max="100.0" start="0.23"/>
    </ScalarVariable>
    <!-- index="24" -->
    <ScalarVariable name="baro_drift" valueReference="31" description="Intensity of the barometer&apos;s random-walk drift in m/sqrt(s) (our choice, 0.01)" causality="parameter" variability="fixed">
      <Real unit="m/s(1/2)" min="0.0" max="10.0" start="0.01"/>
    </ScalarVariable>
    <!-- index="25" -->
    <ScalarVariable name="baro_kf_r" valueReference="32" description="Kalman measurement noise of the bias-corrected barometer (50 m2, chosen by measurement: docs/landing.md)" causality="parameter" variability="fixed">
      <Real unit="m2" min="1e-12" max="1000.0" start="50.0"/>
    </ScalarVariable>
    <!-- index="26" -->
    <ScalarVariable name="baro_bias_time" valueReference="33" description="Time constant of the low-pass estimating the barometer&apos;s offset while the sonar is fused (our choice, 1.5 s)" causality="parameter" variability="fixed">
      <Real unit="s" min="1e-9" max="10000.0" start="1.5"/>
    </ScalarVariable>
    <!-- index="27" -->
    <ScalarVariable name="baro_outlier_max" valueReference="34" description="Barometer readings further than this from the prediction are rejected (our choice, 1 m)" causality="parameter" variability="fixed">
      <Real unit="m" min="1e-9" max="1000.0" start="1.0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
