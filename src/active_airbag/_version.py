"""The package's version, one home for every module that names it."""

__version__ = "0.1.0"
