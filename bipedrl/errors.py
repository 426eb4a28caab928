"""bipedrl's own exception types (one module, imported by whoever raises them)."""

from __future__ import annotations


class ConfigError(ValueError):
    """A configuration value is out of range or inconsistent; the one-line message names the
    key, the value and what is valid."""
