<?xml version="1.0"?>
<model name="t">
  <body name="arm" parent="N" mass="1" cm="0, 0, -1" inertia="1, 1, 1, 0, 0, 0">
    <rotation dofs="h" axes="1"/>
  </body>
  <output name="e" value="kinetic(arm)"/>
</model>
