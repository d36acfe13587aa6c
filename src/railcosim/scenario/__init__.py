"""Scenario files (``files``: TOML with ``extends``, ``--set`` overrides, errors with file and line) and the
effects catalogue a scenario may add to the model by name (``effects``)."""
