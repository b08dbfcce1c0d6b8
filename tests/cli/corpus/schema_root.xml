<?xml version="1.0"?>
<modell name="t"/>
