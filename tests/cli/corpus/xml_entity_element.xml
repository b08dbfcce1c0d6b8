<?xml version="1.0"?>
<!DOCTYPE model [
<!ENTITY arm '<body name="arm" parent="N" mass="1"/>'>
]>
<model name="t">
  &arm;
</model>
