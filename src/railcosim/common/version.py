"""The package's version: one place, read by pyproject.toml (setuptools' dynamic version) and the result folders."""

__version__ = "0.1.0"
