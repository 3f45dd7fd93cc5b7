"""The package's version (pyproject.toml gives the same), written into every run's config.json."""

__version__ = "0.4.0"
