<?xml version="1.0"?>
<?xml version="1.0"?>
<model name="t"/>
