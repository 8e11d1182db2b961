"""The loader's error and warning classes."""

from __future__ import annotations


class PartNetError(ValueError):
    """A PartNet-Mobility object that cannot be used (the message says why and which file)."""


class PartNetWarning(UserWarning):
    """Something in a PartNet-Mobility object was skipped or repaired (the message says what)."""


__all__ = ["PartNetError", "PartNetWarning"]
