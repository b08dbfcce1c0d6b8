<?xml version="1.0" encoding="UTF-8"?>
<!-- Simple pendulum: a point mass on a massless arm, hinged at N's origin about N.y. -->
<model name="pendulum" description="simple pendulum">
  <parameter name="m" value="1" unit="kg" description="bob mass"/>
  <parameter name="L" value="0.5" unit="m" description="arm length"/>
  <parameter name="g" value="9.81" unit="m/s2" description="gravity"/>
  <input name="T" unit="N.m" start="0" description="torque at the pivot"/>
  <gravity vector="-g*N.z"/>
  <body name="arm" parent="N" mass="m" cm="0, 0, -L" inertia="0, 0, 0, 0, 0, 0">
    <rotation dofs="theta" axes="2"/>
  </body>
  <!-- released from rest at 0.5 rad -->
  <initial name="q_theta" value="0.5"/>
  <moment name="drive" body="arm" vector="T*arm.y" reaction="N"/>
  <output name="angle" unit="rad" value="q_theta"/>
  <output name="rate" unit="rad/s" value="dot(angvel(arm), N.y)"/>
  <output name="bob_x" unit="m" value="dot(pos(arm.cm), N.x)"/>
  <experiment start="0" stop="10" step="0.001" tolerance="1e-8"/>
</model>
