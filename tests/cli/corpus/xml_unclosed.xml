<?xml version="1.0"?>
<model name="t">
  <parameter name="a" value="1"/>
