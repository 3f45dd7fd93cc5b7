"""The errors a user can act on, and the one check of a finite number."""

from __future__ import annotations

import math


class ConfigError(ValueError):
    """A configuration value a user can fix; its message says what to change."""


class PluginError(RuntimeError):
    """A user's part (a controller, plant or reference class named on the command line or
    registered) failed in its own code: the message names the part and what it did; the
    exception it raised is the cause (its traceback goes to error.txt)."""


def check_number(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> None:
    """Refuse anything but a finite real number (and, if asked, one > 0 or >= 0)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{name} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise ConfigError(f"{name} must be > 0, got {value!r}")
    if nonnegative and value < 0:
        raise ConfigError(f"{name} must be >= 0, got {value!r}")
