<?xml version="1.0"?>
<!-- a seed for fuzz_model_read: every kind of element in a few lines -->
<model name="features" description="two bodies, every element once">
  <parameter name="m" value="2" unit="kg"/>
  <parameter name="k" value="10*m"/>
  <input name="F" start="0.5"/>
  <gravity vector="-9.81*N.z"/>
  <body name="a" parent="N" mass="m" cm="0, 0, -0.5" inertia="0.2, 0.2, 0.3, 0, 0.01, 0">
    <translation dof="x" direction="N.x"/>
    <rotation dofs="h" axes="2" rot="N.y" ref="N.z"/>
  </body>
  <body name="b" parent="a" mass="1" joint="0, 0, -1" inertia="0.1, 0.1, 0.1, 0, 0, 0">
    <rotation dofs="r1 r2 r3" axes="1 2 3"/>
  </body>
  <point name="P" body="b" at="0.1, 0, -0.2"/>
  <force name="push" body="a" point="a.cm" vector="F*N.x - if(q_x > 1, k*(q_x - 1), 0)*N.x"/>
  <moment name="turn" body="b" reaction="a" vector="-0.1*angvel(b)"/>
  <lineforce name="spring" point1="N.origin" point2="P" magnitude="k*(length - 1) + 0.5*length_rate"/>
  <small names="q_r1 u_r1"/>
  <initial name="q_h" value="0.3"/>
  <initial name="u_x" value="-0.1"/>
  <output name="height" unit="m" value="dot(pos(P), N.z)"/>
  <output name="speed" value="sqrt(dot(vel(P), vel(P)))"/>
  <experiment start="0" stop="2" step="0.01" tolerance="1e-7"/>
</model>
