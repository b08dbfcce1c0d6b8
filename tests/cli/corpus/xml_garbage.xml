this is not XML
