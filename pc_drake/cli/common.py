"""What every ``pc-drake`` command shares: the command registry, argument types, parsing helpers."""

from __future__ import annotations

import argparse
import logging
from dataclasses import dataclass
from typing import Callable

import numpy as np

from pc_drake.errors import ConfigurationError
from pc_drake.settings import COUNT, NON_NEGATIVE, NON_NEGATIVE_INT, POSITIVE, cli_type

__all__ = ["Command", "COMMANDS", "command", "parse_vector", "parse_setting", "merge_settings"]

_COUNT, _NON_NEGATIVE_INT, _POSITIVE = cli_type(COUNT), cli_type(NON_NEGATIVE_INT), cli_type(POSITIVE)
_NON_NEGATIVE = cli_type(NON_NEGATIVE)


@dataclass(frozen=True)
class Command:
    """A sub-command: its name, one-line help, the function that adds its arguments, its handler
    (returns the exit status)."""

    name: str
    help: str
    arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


COMMANDS: dict[str, Command] = {}
"""Every sub-command, in the order the modules register them (the order of ``--help``)."""


def command(name: str, *, help: str, arguments: Callable[[argparse.ArgumentParser], None]):
    """Register the decorated handler as sub-command ``name``."""
    def register(fn):
        COMMANDS[name] = Command(name, help, arguments, fn)
        return fn

    return register


def parse_vector(tokens, name: str = "--q") -> np.ndarray:
    """``["0.1,0.2", "0.3"]`` or ``["0.1 0.2"]`` -> ``array([0.1, 0.2, 0.3])``."""
    if tokens is None:
        raise ConfigurationError(f"{name} is required")
    text = " ".join(tokens).replace(",", " ").split()
    try:
        return np.asarray([float(t) for t in text], dtype=float)
    except ValueError:
        raise ConfigurationError(f"{name}: expected numbers, got {' '.join(tokens)!r}") from None


def _quiet_drake() -> None:
    import pydrake.common  # noqa: F401  (installs the "drake" logger first)

    logging.getLogger("drake").setLevel(logging.WARNING)


def _scene(args):
    from pc_drake.scene import Scene

    return Scene.load(args.scene)


def parse_setting(item: str) -> dict:
    """``--set model.fourier_scale=6`` -> ``{"model": {"fourier_scale": "6"}}`` (values are coerced
    to the setting's type by the training config, which also rejects unknown names)."""
    key, sep, value = item.partition("=")
    names, value = [n.strip() for n in key.split(".")], value.strip()
    if not sep or not all(names) or not value:
        raise ConfigurationError(f"--set expects NAME=VALUE (dotted names for sections, e.g. model.width=128), got {item!r}")
    out: dict = {names[-1]: value}
    for name in reversed(names[:-1]):
        out = {name: out}
    return out


def merge_settings(into: dict, extra: dict) -> None:
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            merge_settings(into[key], value)
        else:
            into[key] = value


def _names(items: list[str] | None) -> list[str] | None:
    """``["a,b", "c"]`` -> ``["a", "b", "c"]``; None stays None."""
    return [x for x in ",".join(items).replace(" ", ",").split(",") if x] if items else None


