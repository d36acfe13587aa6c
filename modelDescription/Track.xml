<?xml version='1.0' encoding='UTF-8'?>
<fmiModelDescription fmiVersion="2.0" modelName="Track" guid="{00000000-0000-0000-0000-000000000000}" description="The track irregularities the car's four wheelsets meet as it runs at constant speed: the cubic spline (not-a-knot) of each quantity of resources/track.csv at each wheelset's position, faded in over the first seconds; no states, the outputs are functions of time" generationTool="railcosim" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Track" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="true" maxOutputDerivativeOrder="0" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false" needsExecutionTool="false" canBeInstantiatedOnlyOncePerProcess="false"/>
  <UnitDefinitions>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="Errors: a missing or malformed resources/track.csv, a wheelset off the track, invalid parameters, calls in the wrong state"/>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logCalls" description="Every FMI call"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="4" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="wheelset[1].vertical" valueReference="1" description="Track irregularity at wheelset 1 (the car's wheelset11, front bogie, leading axle; TrackContact input track.vertical): vertical profile (mean of the rails), z up, faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[1].alignment" valueReference="2" description="Track irregularity at wheelset 1 (the car's wheelset11, front bogie, leading axle; TrackContact input track.alignment): alignment (mean lateral position of the rails), y left, faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[1].crossLevel" valueReference="3" description="Track irregularity at wheelset 1 (the car's wheelset11, front bogie, leading axle; TrackContact input track.crossLevel): cross level: height of the left rail minus the right, faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[1].gauge" valueReference="4" description="Track irregularity at wheelset 1 (the car's wheelset11, front bogie, leading axle; TrackContact input track.gauge): gauge deviation, widening positive (each rail moves out by half), faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[1].verticalRate" valueReference="5" description="Time derivative of wheelset[1].vertical (TrackContact input track.verticalRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[1].alignmentRate" valueReference="6" description="Time derivative of wheelset[1].alignment (TrackContact input track.alignmentRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[1].crossLevelRate" valueReference="7" description="Time derivative of wheelset[1].crossLevel (TrackContact input track.crossLevelRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[1].gaugeRate" valueReference="8" description="Time derivative of wheelset[1].gauge (TrackContact input track.gaugeRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[2].vertical" valueReference="9" description="Track irregularity at wheelset 2 (the car's wheelset12, front bogie, trailing axle; TrackContact input track.vertical): vertical profile (mean of the rails), z up, faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[2].alignment" valueReference="10" description="Track irregularity at wheelset 2 (the car's wheelset12, front bogie, trailing axle; TrackContact input track.alignment): alignment (mean lateral position of the rails), y left, faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[2].crossLevel" valueReference="11" description="Track irregularity at wheelset 2 (the car's wheelset12, front bogie, trailing axle; TrackContact input track.crossLevel): cross level: height of the left rail minus the right, faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[2].gauge" valueReference="12" description="Track irregularity at wheelset 2 (the car's wheelset12, front bogie, trailing axle; TrackContact input track.gauge): gauge deviation, widening positive (each rail moves out by half), faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[2].verticalRate" valueReference="13" description="Time derivative of wheelset[2].vertical (TrackContact input track.verticalRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[2].alignmentRate" valueReference="14" description="Time derivative of wheelset[2].alignment (TrackContact input track.alignmentRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[2].crossLevelRate" valueReference="15" description="Time derivative of wheelset[2].crossLevel (TrackContact input track.crossLevelRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[2].gaugeRate" valueReference="16" description="Time derivative of wheelset[2].gauge (TrackContact input track.gaugeRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[3].vertical" valueReference="17" description="Track irregularity at wheelset 3 (the car's wheelset21, rear bogie, leading axle; TrackContact input track.vertical): vertical profile (mean of the rails), z up, faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[3].alignment" valueReference="18" description="Track irregularity at wheelset 3 (the car's wheelset21, rear bogie, leading axle; TrackContact input track.alignment): alignment (mean lateral position of the rails), y left, faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[3].crossLevel" valueReference="19" description="Track irregularity at wheelset 3 (the car's wheelset21, rear bogie, leading axle; TrackContact input track.crossLevel): cross level: height of the left rail minus the right, faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[3].gauge" valueReference="20" description="Track irregularity at wheelset 3 (the car's wheelset21, rear bogie, leading axle; TrackContact input track.gauge): gauge deviation, widening positive (each rail moves out by half), faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[3].verticalRate" valueReference="21" description="Time derivative of wheelset[3].vertical (TrackContact input track.verticalRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[3].alignmentRate" valueReference="22" description="Time derivative of wheelset[3].alignment (TrackContact input track.alignmentRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[3].crossLevelRate" valueReference="23" description="Time derivative of wheelset[3].crossLevel (TrackContact input track.crossLevelRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[3].gaugeRate" valueReference="24" description="Time derivative of wheelset[3].gauge (TrackContact input track.gaugeRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[4].vertical" valueReference="25" description="Track irregularity at wheelset 4 (the car's wheelset22, rear bogie, trailing axle; TrackContact input track.vertical): vertical profile (mean of the rails), z up, faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[4].alignment" valueReference="26" description="Track irregularity at wheelset 4 (the car's wheelset22, rear bogie, trailing axle; TrackContact input track.alignment): alignment (mean lateral position of the rails), y left, faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[4].crossLevel" valueReference="27" description="Track irregularity at wheelset 4 (the car's wheelset22, rear bogie, trailing axle; TrackContact input track.crossLevel): cross level: height of the left rail minus the right, faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[4].gauge" valueReference="28" description="Track irregularity at wheelset 4 (the car's wheelset22, rear bogie, trailing axle; TrackContact input track.gauge): gauge deviation, widening positive (each rail moves out by half), faded in over ramp" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[4].verticalRate" valueReference="29" description="Time derivative of wheelset[4].vertical (TrackContact input track.verticalRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[4].alignmentRate" valueReference="30" description="Time derivative of wheelset[4].alignment (TrackContact input track.alignmentRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[4].crossLevelRate" valueReference="31" description="Time derivative of wheelset[4].crossLevel (TrackContact input track.crossLevelRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[4].gaugeRate" valueReference="32" description="Time derivative of wheelset[4].gauge (TrackContact input track.gaugeRate): speed times the slope of the spline, with the fade's" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="speed" valueReference="100" description="Running speed of the car along the track (80 km/h: the flagship scenario's)" causality="parameter" variability="fixed">
      <Real min="0.0" max="150.0" unit="m/s" start="22.22222222222222"/>
    </ScalarVariable>
    <ScalarVariable name="start" valueReference="101" description="Position of wheelset 1 along the track (the file's s_m) at t = 0; every wheelset must be on the track throughout the run: start - wheelset[k].offset at least the track's first s_m" causality="parameter" variability="fixed">
      <Real unit="m" start="21.5"/>
    </ScalarVariable>
    <ScalarVariable name="ramp" valueReference="102" description="Duration over which the irregularities fade in from zero (smoothstep), so that a run starts from rest; 0: no fade" causality="parameter" variability="fixed">
      <Real min="0.0" max="100.0" unit="s" start="2.0"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[1].offset" valueReference="103" description="Distance of wheelset 1 (the car's wheelset11) behind wheelset 1 along the track: the first wheelset itself, in the flagship car" causality="parameter" variability="fixed">
      <Real min="0.0" max="1000.0" unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[2].offset" valueReference="104" description="Distance of wheelset 2 (the car's wheelset12) behind wheelset 1 along the track: one wheelbase (2.5 m) behind, in the flagship car" causality="parameter" variability="fixed">
      <Real min="0.0" max="1000.0" unit="m" start="2.5"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[3].offset" valueReference="105" description="Distance of wheelset 3 (the car's wheelset21) behind wheelset 1 along the track: the bogie distance (19 m) behind, in the flagship car" causality="parameter" variability="fixed">
      <Real min="0.0" max="1000.0" unit="m" start="19.0"/>
    </ScalarVariable>
    <ScalarVariable name="wheelset[4].offset" valueReference="106" description="Distance of wheelset 4 (the car's wheelset22) behind wheelset 1 along the track: the bogie distance and a wheelbase (21.5 m) behind, in the flagship car" causality="parameter" variability="fixed">
      <Real min="0.0" max="1000.0" unit="m" start="21.5"/>
    </ScalarVariable>
    <ScalarVariable name="track.begin" valueReference="200" description="First distance s_m of the track in resources/track.csv" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="track.end" valueReference="201" description="Last distance s_m of the track in resources/track.csv: a wheelset past it is an error" causality="calculatedParameter" variability="fixed" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1"/>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1"/>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>