"""The built-in scenarios as scenario files: the bases a study varies (``base = NAME``)."""
