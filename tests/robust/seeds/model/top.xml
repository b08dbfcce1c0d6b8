<?xml version="1.0" encoding="UTF-8"?>
<!-- A symmetric spinning top on a fixed frictionless pivot at N's origin, mass center on its
     symmetry axis above the pivot, under gravity. -->
<model name="top" description="heavy symmetric top on a fixed pivot">
  <parameter name="g" value="9.81" unit="m/s2"/>
  <parameter name="m" value="0.3" unit="kg"/>
  <parameter name="h" value="0.04" unit="m" description="mass center above the pivot"/>
  <parameter name="A" value="4e-4" unit="kg.m2" description="moment about x and y, at the mass center"/>
  <parameter name="C" value="6e-4" unit="kg.m2" description="moment about the symmetry axis z"/>
  <gravity vector="-g*N.z"/>
  <body name="top" parent="N" mass="m" cm="0, 0, h" inertia="A, A, C, 0, 0, 0">
    <rotation dofs="a b c" axes="1 2 3"/>
  </body>
  <!-- tilted 0.3 rad about N.x, spinning at 150 rad/s about its symmetry axis (u_c: angular
       velocity along top.z), well above the 34 rad/s a sleeping top of these values needs -->
  <initial name="q_a" value="0.3"/>
  <initial name="u_c" value="150"/>
  <output name="tilt" unit="rad" value="acos(dot(top.z, N.z))" description="symmetry axis from vertical"/>
  <output name="spin" unit="rad/s" value="dot(angvel(top), top.z)"/>
  <output name="heading" unit="rad" value="atan2(dot(top.z, N.y), dot(top.z, N.x))" description="azimuth of the symmetry axis"/>
  <output name="cm_height" unit="m" value="dot(pos(top.cm), N.z)"/>
  <experiment start="0" stop="5" step="0.001" tolerance="1e-8"/>
</model>
