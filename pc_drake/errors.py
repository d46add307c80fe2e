"""Exceptions raised for bad input.

Every user-facing failure is a ``PcDrakeError`` with a one-line message; the CLI
prints it and exits with status 2 instead of showing a traceback.
"""

from __future__ import annotations

__all__ = ["PcDrakeError", "SceneError", "ConfigurationError", "CheckpointError"]


class PcDrakeError(ValueError):
    """Base class of every error caused by bad input (a one-line message)."""


class SceneError(PcDrakeError):
    """Unknown scene name or malformed scene file."""


class ConfigurationError(PcDrakeError):
    """A robot configuration of the wrong length, non-finite, or out of limits."""


class CheckpointError(PcDrakeError):
    """A missing, corrupt or mismatched model file."""
