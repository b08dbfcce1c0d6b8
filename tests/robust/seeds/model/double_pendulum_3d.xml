<?xml version="1.0" encoding="UTF-8"?>
<!-- 3D double pendulum: two rigid links, each on a 1-DOF hinge; the hinge axes are not parallel
     and the lower one is not along an axis of the upper link; mass centers off the link lines;
     full inertia matrices with products. -->
<model name="double_pendulum_3d" description="3D double pendulum with skew hinges">
  <parameter name="g" value="9.81" unit="m/s2"/>
  <!-- upper link: hinge about N.x at N's origin -->
  <parameter name="m1" value="1.5" unit="kg"/>
  <parameter name="c1x" value="0.05" unit="m"/>
  <parameter name="c1y" value="0.03" unit="m"/>
  <parameter name="c1z" value="-0.35" unit="m"/>
  <parameter name="I1xx" value="0.06" unit="kg.m2"/>
  <parameter name="I1yy" value="0.055" unit="kg.m2"/>
  <parameter name="I1zz" value="0.012" unit="kg.m2"/>
  <parameter name="I1xy" value="0.004" unit="kg.m2"/>
  <parameter name="I1xz" value="-0.003" unit="kg.m2"/>
  <parameter name="I1yz" value="0.002" unit="kg.m2"/>
  <parameter name="j2x" value="0.02" unit="m" description="lower hinge point in the upper link"/>
  <parameter name="j2z" value="-0.7" unit="m"/>
  <!-- lower link: hinge along 0.3 x + y + 0.2 z of the upper link -->
  <parameter name="a2x" value="0.3"/>
  <parameter name="a2z" value="0.2"/>
  <parameter name="m2" value="0.8" unit="kg"/>
  <parameter name="c2x" value="0.04" unit="m"/>
  <parameter name="c2y" value="-0.02" unit="m"/>
  <parameter name="c2z" value="-0.3" unit="m"/>
  <parameter name="I2xx" value="0.025" unit="kg.m2"/>
  <parameter name="I2yy" value="0.03" unit="kg.m2"/>
  <parameter name="I2zz" value="0.008" unit="kg.m2"/>
  <parameter name="I2xy" value="-0.002" unit="kg.m2"/>
  <parameter name="I2xz" value="0.0015" unit="kg.m2"/>
  <parameter name="I2yz" value="-0.001" unit="kg.m2"/>
  <gravity vector="-g*N.z"/>
  <body name="upper" parent="N" mass="m1" cm="c1x, c1y, c1z"
        inertia="I1xx, I1yy, I1zz, I1xy, I1xz, I1yz">
    <rotation dofs="a" axes="1"/>
  </body>
  <!-- axes="2": b2 along rot; ref defaults to upper.z, not perpendicular to rot -->
  <body name="lower" parent="upper" mass="m2" cm="c2x, c2y, c2z"
        inertia="I2xx, I2yy, I2zz, I2xy, I2xz, I2yz" joint="j2x, 0, j2z">
    <rotation dofs="b" axes="2" rot="a2x*upper.x + upper.y + a2z*upper.z"/>
  </body>
  <!-- released from rest with both hinges deflected -->
  <initial name="q_a" value="0.8"/>
  <initial name="q_b" value="-0.5"/>
  <point name="tip" body="lower" at="0, 0, 2*c2z"/>
  <output name="angle_a" unit="rad" value="q_a"/>
  <output name="angle_b" unit="rad" value="q_b"/>
  <output name="tip_height" unit="m" value="dot(pos(tip), N.z)"/>
  <output name="tip_speed" unit="m/s" value="mag(vel(tip))"/>
  <experiment start="0" stop="10" step="0.001" tolerance="1e-8"/>
</model>
