<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="QzsIsolator" guid="{ba75b79b-ef7e-1eb0-e7ea-c2372d1d5042}" description="Impact and vibration isolator with quasi-zero stiffness and displacement-dependent Coulomb friction; events (stops, stick-slip, friction kinks) located in time" author="QzsIsolator developers" version="0.1.0" generationTool="qzs_isolator (Rust)" variableNamingConvention="flat" numberOfEventIndicators="9">
  <ModelExchange modelIdentifier="QzsIsolator" needsExecutionTool="false" completedIntegratorStepNotNeeded="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true"/>
  <CoSimulation modelIdentifier="QzsIsolator" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="true" maxOutputDerivativeOrder="1" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true"/>
  <UnitDefinitions>
    <Unit name="1"><BaseUnit/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="1/m"><BaseUnit m="-1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="W"><BaseUnit kg="1" m="2" s="-3"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Friction mode switches (stop, stick, breakaway) and friction-law kinks"/>
    <Category name="logCalls" description="FMI function calls"/>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusError" description="Errors: invalid arguments, illegal calls, failed steps"/>
    <Category name="logStatusFatal" description="Fatal errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="2" tolerance="1e-8" stepSize="0.001"/>
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="m" valueReference="0" description="Protected mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" start="142.85"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="g" valueReference="1" description="Gravity, acting in +x (down)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" start="9.82"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="h" valueReference="2" description="tanh fit R = h*tanh(k*(x+x0)+d) - a: amplitude" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N" start="53500"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="k" valueReference="3" description="tanh fit: rate" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1/m" min="0" start="6.5"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="d" valueReference="4" description="tanh fit: phase (dimensionless)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" start="1.74"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="a" valueReference="5" description="tanh fit: offset" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N" start="50302.12"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="x0" valueReference="6" description="Offset of the spring characteristic: R(x) = F(x + x0)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.045"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="l1" valueReference="7" description="Geometric model: unstrained length of spring pair 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.6"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="l2" valueReference="8" description="Geometric model: unstrained length of spring pair 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.59"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="c1" valueReference="9" description="Geometric model: rate of each spring of pair 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" min="0" start="57900"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="c2" valueReference="10" description="Geometric model: rate of each spring of pair 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" min="0" start="6960"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="alpha1" valueReference="11" description="Geometric model: unstrained inclination of pair 1 from the axis of motion" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" displayUnit="deg" min="0" max="3.141592653589793" start="1.1344640137963142"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="alpha2" valueReference="12" description="Geometric model: unstrained inclination of pair 2 from the axis of motion" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" displayUnit="deg" min="0" max="3.141592653589793" start="0.20943951023931956"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="c_lin" valueReference="13" description="Linear model: spring rate" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" min="0" start="31173"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="b0" valueReference="14" description="Friction scale: the friction level is at most b0/2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N" min="0" start="3366.69"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="x_star" valueReference="15" description="Variable friction: end of the friction ramp (section AB)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.35"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="c_v" valueReference="16" description="Viscous damping coefficient" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" min="0" start="0"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="x_start" valueReference="17" description="Initial displacement (+ down)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="v_start" valueReference="18" description="Initial velocity (+ down); the default gives 2000 J to 142.85 kg" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="5.291634914655725"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="m_base" valueReference="19" description="Base mass: 0 for a base whose motion is prescribed by a_base; &gt; 0 for a base mass the FMU carries, driven by F_ext, which must then be set before initialization ends (force coupling: no output depends directly on F_ext through the base's motion)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" start="0"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="x_stroke_max" valueReference="20" description="Compression stroke limit: with end_stops the body presses into the lower end stop beyond it" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.8"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="x_stroke_min" valueReference="21" description="Rebound stroke limit: with end_stops the body presses into the upper end stop beyond it (x_stroke_min &lt; x_stroke_max)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="-0.3"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="k_stop" valueReference="22" description="End stop contact stiffness: the spring on the penetration past the limit (N/m^n with stop_law = 2, Hunt-Crossley)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" min="0" start="10000000"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="c_stop" valueReference="23" description="End stop contact damping: the damper on the penetration's rate while past the limit (N.s/m^(n+1) with stop_law = 2, Hunt-Crossley); 0: elastic stop" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" min="0" start="20000"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="stop_exponent" valueReference="24" description="Exponent n of the Hunt-Crossley end stop law (stop_law = 2), n &gt;= 1; 1.5 is Hertz's for a curved contact" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1" start="1.5"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="stop_law" valueReference="104" description="End stop contact law, F = max(0, law), never pulling: 1 Kelvin-Voigt, k_stop delta + c_stop delta' (the force steps to c_stop v at the entry); 2 Hunt-Crossley, k_stop delta^n + c_stop delta^n delta' (no step), n = stop_exponent" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="2" start="1"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="spring_model" valueReference="100" description="Restoring force model: 1 tanh (the paper's fit, eq. 10), 2 geometric (two pairs of inclined springs, eq. 1), 3 linear (reference spring c_lin)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="3" start="1"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="friction_model" valueReference="101" description="Friction level model: 0 none, 1 constant (b0/2), 2 variable (paper eq. 9: 0 for x &lt;= 0, a ramp to b0/2 at x_star, b0/2 beyond)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="2" start="2"/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="start_in_equilibrium" valueReference="102" description="true: start at the static equilibrium R(x) = m (g - a_base(0)) nearest to x = 0; x_start is then ignored" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- 30 -->
    <ScalarVariable name="end_stops" valueReference="103" description="true: hard end stops at x_stroke_max (compression) and x_stroke_min (rebound), with the contact law k_stop, c_stop; false (default): the stroke is unlimited" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- 31 -->
    <ScalarVariable name="a_base" valueReference="200" description="Acceleration of the base in the inertial frame, + down (at rest 0, free fall +g; a shock that pushes the base up into the body is negative); read when m_base = 0" causality="input" variability="continuous">
      <Real unit="m/s2" start="0"/>
    </ScalarVariable>
    <!-- 32 -->
    <ScalarVariable name="F_ext" valueReference="201" description="Force of the surrounding structure on the base mass (+ down); read when m_base &gt; 0" causality="input" variability="continuous">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- 33 -->
    <ScalarVariable name="x" valueReference="300" description="Displacement of the body relative to the base (+ down)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 34 -->
    <ScalarVariable name="v" valueReference="301" description="Velocity of the body relative to the base (+ down)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 35 -->
    <ScalarVariable name="a_body" valueReference="302" description="Absolute acceleration of the body, a_b + x'' with a_b the base's (+ down)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- 36 -->
    <ScalarVariable name="F_spring" valueReference="303" description="Restoring force R(x) (+ up on the body)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 37 -->
    <ScalarVariable name="F_friction" valueReference="304" description="Friction force on the body (+ up)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 38 -->
    <ScalarVariable name="F_base" valueReference="305" description="Total force the isolator passes to the base, R + friction + damper + end stop contact (+ down)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 39 -->
    <ScalarVariable name="E_dissipated" valueReference="306" description="Work done by friction and the dampers (c_v, and c_stop in contact with an end stop) since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <!-- 40 -->
    <ScalarVariable name="x_max" valueReference="307" description="Largest x since the start: located exactly in Co-Simulation; in Model Exchange the largest x at the stops and at the points the importer accepted or read outputs at (never below an x that was output)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 41 -->
    <ScalarVariable name="x_min" valueReference="308" description="Smallest x since the start: located exactly in Co-Simulation; in Model Exchange the smallest x at the stops and at the points the importer accepted or read outputs at (never above an x that was output)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 42 -->
    <ScalarVariable name="a_body_peak" valueReference="309" description="Largest abs(a_body) since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- 43 -->
    <ScalarVariable name="stuck" valueReference="310" description="Body held by static friction" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- 44 -->
    <ScalarVariable name="a_body_max" valueReference="311" description="Largest a_body since the start (signed; located on the solution)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- 45 -->
    <ScalarVariable name="a_body_min" valueReference="312" description="Smallest a_body since the start (signed; located on the solution)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- 46 -->
    <ScalarVariable name="F_base_max" valueReference="313" description="Largest F_base since the start (signed, + down; located on the solution)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 47 -->
    <ScalarVariable name="F_base_min" valueReference="314" description="Smallest F_base since the start (signed, + down; located on the solution)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 48 -->
    <ScalarVariable name="sliding" valueReference="315" description="Friction mode: +1 sliding down, -1 sliding up, 0 stuck" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <!-- 49 -->
    <ScalarVariable name="x_base" valueReference="316" description="Absolute displacement of the base since the start (+ down)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 50 -->
    <ScalarVariable name="v_base" valueReference="317" description="Absolute velocity of the base (+ down; 0 at the start)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 51 -->
    <ScalarVariable name="stop_contacts" valueReference="318" description="Number of contacts with an end stop since the start (bottoming or topping out; with end_stops)" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <!-- 52 -->
    <ScalarVariable name="stroke_margin" valueReference="319" description="Smallest distance left to either stroke limit since the start, min(x_stroke_max - x_max, x_min - x_stroke_min); negative: a limit was passed (by the penetration with end_stops, by the overshoot without)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 53 -->
    <ScalarVariable name="in_valid_range" valueReference="320" description="The motion has stayed inside the valid range of the restoring-force characteristic since the start (tanh fit: x &gt;= -x0; without end_stops, every model only within the stroke, x_stroke_min &lt;= x &lt;= x_stroke_max)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- 54 -->
    <ScalarVariable name="t_left_valid_range" valueReference="321" description="First time the motion left the valid range of the restoring-force characteristic (located on the solution); -1 if it never has" causality="output" variability="continuous" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- 55 -->
    <ScalarVariable name="t_last_stick" valueReference="322" description="Last time the body came to rest held by static friction; -1 if it never has (with the body stuck at the end: the time of the final stick)" causality="output" variability="continuous" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- 56 -->
    <ScalarVariable name="residual_amplitude" valueReference="323" description="Half the last swing of x: half the distance between its last two turning points while the body moves; 0 before the second, and 0 while static friction holds the body (a stuck body has no residual oscillation)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 57 -->
    <ScalarVariable name="x_offset" valueReference="324" description="x minus the static equilibrium of the body with the base at rest (R(x) = m g nearest to 0): the residual deflection" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 58 -->
    <ScalarVariable name="der(x)" valueReference="400" description="Derivative of the continuous state x (Model Exchange): v" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="33"/>
    </ScalarVariable>
    <!-- 59 -->
    <ScalarVariable name="der(v)" valueReference="401" description="Derivative of the continuous state v (Model Exchange): x''; 0 while stuck" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="34"/>
    </ScalarVariable>
    <!-- 60 -->
    <ScalarVariable name="der(E_dissipated)" valueReference="402" description="Derivative of the continuous state E_dissipated (Model Exchange): the power of friction and damper" causality="local" variability="continuous" initial="calculated">
      <Real unit="W" derivative="39"/>
    </ScalarVariable>
    <!-- 61 -->
    <ScalarVariable name="der(x_base)" valueReference="403" description="Derivative of the continuous state x_base (Model Exchange): v_base" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="49"/>
    </ScalarVariable>
    <!-- 62 -->
    <ScalarVariable name="der(v_base)" valueReference="404" description="Derivative of the continuous state v_base (Model Exchange): the base's acceleration (a_base when m_base = 0)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="50"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="33" dependencies="33"/>
      <Unknown index="34" dependencies="34"/>
      <Unknown index="35" dependencies="31 32 33 34"/>
      <Unknown index="36" dependencies="33"/>
      <Unknown index="37" dependencies="31 32 33 34"/>
      <Unknown index="38" dependencies="31 32 33 34"/>
      <Unknown index="39" dependencies="39"/>
      <Unknown index="40" dependencies="33"/>
      <Unknown index="41" dependencies="33"/>
      <Unknown index="42" dependencies="31 32 33 34"/>
      <Unknown index="43" dependencies="31 32 33 34"/>
      <Unknown index="44" dependencies="31 32 33 34"/>
      <Unknown index="45" dependencies="31 32 33 34"/>
      <Unknown index="46" dependencies="31 32 33 34"/>
      <Unknown index="47" dependencies="31 32 33 34"/>
      <Unknown index="48" dependencies="31 32 33 34"/>
      <Unknown index="49" dependencies="49"/>
      <Unknown index="50" dependencies="50"/>
      <Unknown index="51" dependencies=""/>
      <Unknown index="52" dependencies="33"/>
      <Unknown index="53" dependencies=""/>
      <Unknown index="54" dependencies=""/>
      <Unknown index="55" dependencies="31 32"/>
      <Unknown index="56" dependencies=""/>
      <Unknown index="57" dependencies="33"/>
    </Outputs>
    <Derivatives>
      <Unknown index="58" dependencies="34"/>
      <Unknown index="59" dependencies="33 34 31 32"/>
      <Unknown index="60" dependencies="33 34"/>
      <Unknown index="61" dependencies="50"/>
      <Unknown index="62" dependencies="33 34 31 32"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="33" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 18 20 27 29 31 32"/>
      <Unknown index="34" dependencies="19"/>
      <Unknown index="35" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32"/>
      <Unknown index="36" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 18 20 27 29 31 32"/>
      <Unknown index="37" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32"/>
      <Unknown index="38" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32"/>
      <Unknown index="39" dependencies=""/>
      <Unknown index="40" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 18 20 27 29 31 32"/>
      <Unknown index="41" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 18 20 27 29 31 32"/>
      <Unknown index="42" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32"/>
      <Unknown index="43" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32"/>
      <Unknown index="44" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32"/>
      <Unknown index="45" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32"/>
      <Unknown index="46" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32"/>
      <Unknown index="47" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32"/>
      <Unknown index="48" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32"/>
      <Unknown index="49" dependencies=""/>
      <Unknown index="50" dependencies=""/>
      <Unknown index="51" dependencies=""/>
      <Unknown index="52" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 18 20 21 22 27 29 31 32"/>
      <Unknown index="53" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 18 20 27 29 31 32"/>
      <Unknown index="54" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 18 20 27 29 31 32"/>
      <Unknown index="55" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32"/>
      <Unknown index="56" dependencies=""/>
      <Unknown index="57" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 18 20 27 29 31 32"/>
      <Unknown index="58" dependencies="19"/>
      <Unknown index="59" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32"/>
      <Unknown index="60" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32"/>
      <Unknown index="61" dependencies=""/>
      <Unknown index="62" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
