"""The shipped scenarios (YAML), package data found with ``importlib.resources``."""
