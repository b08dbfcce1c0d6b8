<?xml version="1.0"?>
<model name="t">
  <body name="arm" parent="N" mass="1" cm="0, 0, -1" inertia="1, 1, 1, 0, 0, 0">
    <rotation dofs="h" axes="1"/>
  </body>
  <body name="b" parent="arm" mass="1" inertia="1, 1, 1, 0, 0, 0" >
    <translation dof="x" direction="arm.x"/>
    <translation dof="y" direction="arm.y"/>
    <translation dof="z" direction="arm.x + arm.y"/>
  </body>
</model>
