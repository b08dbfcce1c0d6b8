<?xml version="1.0" encoding="UTF-8"?>
<!-- satellite.xml with the bus attitude in Euler parameters (coordinates="euler": states
     q_bus_e0..e3 for the speeds u_phi u_theta u_psi, no singular attitude; q_phi q_theta q_psi
     are the 1-2-3 angles of the parameters, for the outputs); otherwise identical. The spacecraft
     of Sayers' formalism paper (Table 2, Table 11): bus, clock, camera and a boom on a two-axis
     flexure. The numbers and their source are in README.md. -->
<model name="satellite_euler" description="slewing spacecraft: bus, clock, camera, flexible boom; bus attitude in Euler parameters">
  <!-- bus [B] -->
  <parameter name="mB" value="410" unit="kg" description="bus mass"/>
  <parameter name="IBxx" value="115" unit="kg.m2"/>
  <parameter name="IByy" value="316" unit="kg.m2"/>
  <parameter name="IBzz" value="440" unit="kg.m2"/>
  <parameter name="IBxy" value="-14" unit="kg.m2"/>
  <parameter name="IBxz" value="14" unit="kg.m2"/>
  <parameter name="IByz" value="-34.6" unit="kg.m2"/>
  <!-- clock [C] -->
  <parameter name="mC" value="6.8" unit="kg" description="clock mass"/>
  <parameter name="ICt" value="0.35" unit="kg.m2" description="clock moment about x and y"/>
  <parameter name="ICa" value="0" unit="kg.m2" description="clock moment about its spin axis"/>
  <parameter name="LCz" value="1.5" unit="m" description="clock joint below the bus mass center"/>
  <parameter name="hC" value="0.75" unit="m" description="clock mass center above its joint"/>
  <!-- camera [D], numbers in axes parallel to the clock's at zero camera angle -->
  <parameter name="mD" value="57.5" unit="kg" description="camera mass"/>
  <parameter name="IDxx" value="4.85" unit="kg.m2"/>
  <parameter name="IDyy" value="2.2" unit="kg.m2"/>
  <parameter name="IDzz" value="5.5" unit="kg.m2"/>
  <parameter name="IDxy" value="0.41" unit="kg.m2"/>
  <parameter name="IDxz" value="-0.07" unit="kg.m2"/>
  <parameter name="IDyz" value="0.54" unit="kg.m2"/>
  <parameter name="LDy" value="-0.1" unit="m" description="camera joint from the clock mass center, y"/>
  <parameter name="LDz" value="-0.75" unit="m" description="camera joint from the clock mass center, z"/>
  <parameter name="hDy" value="0.22" unit="m" description="camera mass center from its joint, y"/>
  <parameter name="hDz" value="-0.2" unit="m" description="camera mass center from its joint, z"/>
  <!-- flexure [E] and boom [F] -->
  <parameter name="LEy" value="-1.2" unit="m" description="boom joint from the bus mass center, y"/>
  <parameter name="mF" value="10.7" unit="kg" description="boom mass"/>
  <parameter name="IFt" value="27.2" unit="kg.m2" description="boom moment about x and z"/>
  <parameter name="IFa" value="0.2" unit="kg.m2" description="boom moment about its length (y)"/>
  <parameter name="hFy" value="-3.3" unit="m" description="boom mass center from its joint, y"/>
  <parameter name="kE" value="2000" unit="N.m/rad" description="flexure stiffness about b3"/>
  <parameter name="cE" value="10" unit="N.m.s/rad" description="flexure damping about b3"/>
  <parameter name="kF" value="2000" unit="N.m/rad" description="flexure stiffness about e1"/>
  <parameter name="cF" value="10" unit="N.m.s/rad" description="flexure damping about e1"/>

  <input name="Tclock" unit="N.m" description="clock motor torque about b3 (reaction on the bus)"/>
  <input name="Tcamera" unit="N.m" description="camera motor torque about the camera joint axis (reaction on the clock)"/>

  <!-- no gravity -->
  <body name="bus" parent="N" mass="mB" cm="0, 0, 0"
        inertia="IBxx, IByy, IBzz, IBxy, IBxz, IByz">
    <translation dof="x" direction="N.x"/>
    <translation dof="y" direction="N.y"/>
    <translation dof="z" direction="N.z"/>
    <rotation dofs="phi theta psi" axes="1 2 3" coordinates="euler"/>
  </body>
  <!-- bus origin = bus mass center, so the clock joint is (0, 0, -LCz) in the bus frame -->
  <body name="clock" parent="bus" mass="mC" cm="0, 0, hC" inertia="ICt, ICt, ICa, 0, 0, 0"
        joint="0, 0, -LCz">
    <rotation dofs="C" axes="3"/>
  </body>
  <!-- joint: clock mass center (0, 0, hC) + (0, LDy, LDz); axis -clock.x; camera axes
       d1 = -c1, d2 = -c2, d3 = c3, so the mass center's y and the products Ixz, Iyz change sign
       from the clock-parallel numbers -->
  <body name="camera" parent="clock" mass="mD" cm="0, -hDy, hDz"
        inertia="IDxx, IDyy, IDzz, IDxy, -IDxz, -IDyz" joint="0, LDy, hC + LDz">
    <rotation dofs="D" axes="1" rot="-clock.x" ref="-clock.y"/>
  </body>
  <body name="flex" parent="bus" joint="0, LEy, 0">
    <rotation dofs="E" axes="3"/>
  </body>
  <body name="boom" parent="flex" mass="mF" cm="0, hFy, 0" inertia="IFt, IFa, IFt, 0, 0, 0">
    <rotation dofs="F" axes="1"/>
  </body>

  <moment name="flexE" body="flex" vector="-(kE*q_E + cE*u_E)*bus.z" reaction="bus"/>
  <moment name="flexF" body="boom" vector="-(kF*q_F + cF*u_F)*flex.x" reaction="flex"/>
  <moment name="clock_motor" body="clock" vector="Tclock*bus.z" reaction="bus"/>
  <moment name="camera_motor" body="camera" vector="Tcamera*camera.x" reaction="clock"/>

  <output name="phi" unit="rad" value="q_phi" description="bus attitude, 1st of the 1-2-3 angles"/>
  <output name="theta" unit="rad" value="q_theta" description="bus attitude, 2nd angle"/>
  <output name="psi" unit="rad" value="q_psi" description="bus attitude, 3rd angle"/>
  <output name="clock_angle" unit="rad" value="q_C"/>
  <output name="camera_angle" unit="rad" value="q_D"/>
  <output name="clock_rate" unit="rad/s" value="u_C" description="clock rate relative to the bus"/>
  <output name="camera_rate" unit="rad/s" value="u_D" description="camera rate relative to the clock"/>
  <output name="boom_E" unit="rad" value="q_E" description="boom flexure angle about b3"/>
  <output name="boom_F" unit="rad" value="q_F" description="boom flexure angle about e1"/>
  <output name="wx" unit="rad/s" value="dot(angvel(bus), bus.x)" description="bus angular rate, b1"/>
  <output name="wy" unit="rad/s" value="dot(angvel(bus), bus.y)" description="bus angular rate, b2"/>
  <output name="wz" unit="rad/s" value="dot(angvel(bus), bus.z)" description="bus angular rate, b3"/>
  <!-- typical magnitudes in a slew with motor torques of a few mN.m: the absolute tolerance of
       each state is the relative tolerance times its nominal (the boom moves by microradians) -->
  <nominal name="q_x" value="1e-2"/> <nominal name="q_y" value="1e-2"/> <nominal name="q_z" value="1e-2"/>
  <nominal name="q_E" value="1e-6"/> <nominal name="q_F" value="1e-6"/>
  <nominal name="u_x" value="1e-4"/> <nominal name="u_y" value="1e-4"/> <nominal name="u_z" value="1e-4"/>
  <nominal name="u_phi" value="1e-4"/> <nominal name="u_theta" value="1e-4"/> <nominal name="u_psi" value="1e-4"/>
  <nominal name="u_C" value="1e-2"/> <nominal name="u_D" value="1e-2"/>
  <nominal name="u_E" value="1e-6"/> <nominal name="u_F" value="1e-6"/>
  <experiment start="0" stop="10" step="0.01" tolerance="1e-8"/>
</model>
