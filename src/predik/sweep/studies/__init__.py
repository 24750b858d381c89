"""The built-in studies (``predik sweep NAME``), one TOML file each."""
