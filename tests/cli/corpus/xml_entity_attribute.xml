<?xml version="1.0"?>
<!DOCTYPE model [<!ENTITY one "1">]>
<model name="t">
  <parameter name="a" value="&one;"/>
</model>
