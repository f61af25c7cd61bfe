"""What users hand the suite: TOML files read into one clear error each (``reading``), scenario
files and the built-in suite in ``scenarios/*.toml`` (``scenario_file``)."""
