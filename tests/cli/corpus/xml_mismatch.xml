<?xml version="1.0"?>
<model name="t">
  <body name="a" parent="N">
  </bodyy>
</model>
