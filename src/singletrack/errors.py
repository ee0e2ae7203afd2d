"""Exception types, built on the built-ins (as ``control/exception.py`` does).

Every message names the key path or argument, the value given and what is allowed, so a
user can fix the input without reading a traceback.
"""

from __future__ import annotations

__all__ = ["SingletrackError", "ConfigError", "ParameterError", "DesignError", "SchemeError"]


class SingletrackError(Exception):
    """Base class of every error raised on purpose by :mod:`singletrack`."""


class ConfigError(SingletrackError, ValueError):
    """A configuration value is missing, misspelled, of the wrong type or out of range.

    Parameters
    ----------
    path : str
        Dotted key path, e.g. ``"tire.front.L"``.
    value : object
        The value that was given.
    allowed : str
        What is allowed, in words (``"a number > 0"``).
    hint : str, optional
        How to fix it.
    """

    def __init__(self, path: str, value: object, allowed: str, hint: str = "") -> None:
        self.path = path
        self.value = value
        self.allowed = allowed
        self.hint = hint
        msg = f"`{path}` = {value!r} is not allowed: expected {allowed}."
        if hint:
            msg += f" {hint}"
        super().__init__(msg)


class ParameterError(ConfigError):
    """A physical parameter violates the model's assumptions (same fields as ConfigError)."""


class DesignError(SingletrackError, ValueError):
    """Controller design is impossible for the given pair or request."""


class SchemeError(SingletrackError, ValueError):
    """A numerical scheme cannot run with the requested settings (e.g. above its CFL limit)."""
