"""Exceptions raised for bad input.

Every user-facing failure is a ``PcDrakeError`` with a one-line message; the CLI
prints it and exits with status 2 instead of showing a traceback.
"""

from __future__ import annotations

__all__ = ["PcDrakeError", "SceneError", "ConfigurationError", "CheckpointError", "first_line"]


class PcDrakeError(ValueError):
    """Base class of every error caused by bad input (a one-line message)."""


class SceneError(PcDrakeError):
    """Unknown scene name or malformed scene file."""


class ConfigurationError(PcDrakeError):
    """A robot configuration of the wrong length, non-finite, or out of limits."""


class CheckpointError(PcDrakeError):
    """A missing, corrupt or mismatched model file."""


def first_line(exc: BaseException, limit: int = 300) -> str:
    """The first line of an exception's message (its type name when the message is empty),
    whitespace collapsed: what a one-line error quotes of a lower-level failure."""
    import re

    text = str(exc).strip()
    text = re.sub(r"\s+", " ", text.splitlines()[0]) if text else type(exc).__name__
    return text[:limit]
