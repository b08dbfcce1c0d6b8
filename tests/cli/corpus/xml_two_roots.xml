<?xml version="1.0"?>
<model name="t">
</model>
<model name="u"/>
