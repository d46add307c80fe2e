"""Numeric settings checked once, the same way for the CLI and the Python API.

A ``Rule`` says what a number must be (an integer or not, finite, its lower bound, whether
None is allowed); ``check`` applies one rule and raises a one-line ``ConfigurationError``;
``check_fields`` applies a table of rules to a config object; ``cli_type`` turns a rule into an
``argparse`` type, so a bad option is argparse's usual one-line error (exit status 2).
"""

from __future__ import annotations

import argparse
import math
import numbers
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from pc_drake.errors import ConfigurationError

__all__ = ["Rule", "POSITIVE", "NON_NEGATIVE", "FRACTION", "FINITE", "COUNT", "NON_NEGATIVE_INT",
           "OPTIONAL_POSITIVE", "OPTIONAL_NON_NEGATIVE", "OPTIONAL_COUNT", "check", "check_fields", "cli_type"]


@dataclass(frozen=True)
class Rule:
    """What a numeric setting must be."""

    integer: bool = False
    low: float | None = None
    low_inclusive: bool = True
    high: float | None = None
    optional: bool = False

    def describe(self) -> str:
        what = "an integer" if self.integer else "a finite number"
        if self.low is not None and self.high is not None:
            what += f" in [{self.low:g}, {self.high:g}]"
        elif self.low is not None:
            what += f" {'>=' if self.low_inclusive else '>'} {self.low:g}"
        return what + (" (or None)" if self.optional else "")


POSITIVE = Rule(low=0.0, low_inclusive=False)
NON_NEGATIVE = Rule(low=0.0)
FRACTION = Rule(low=0.0, high=1.0)
FINITE = Rule()
COUNT = Rule(integer=True, low=1)
NON_NEGATIVE_INT = Rule(integer=True, low=0)
OPTIONAL_POSITIVE = Rule(low=0.0, low_inclusive=False, optional=True)
OPTIONAL_NON_NEGATIVE = Rule(low=0.0, optional=True)
OPTIONAL_COUNT = Rule(integer=True, low=1, optional=True)
OPTIONAL_NON_NEGATIVE_INT = Rule(integer=True, low=0, optional=True)


def check(name: str, value: Any, rule: Rule) -> Any:
    """``value`` if it satisfies ``rule``, else ``ConfigurationError`` (one line)."""
    if value is None and rule.optional:
        return value
    bad = ConfigurationError(f"{name} must be {rule.describe()}, got {value!r}")
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise bad  # complex numbers, strings, arrays and None are not settings
    number = float(value)
    if not math.isfinite(number):
        raise bad
    if rule.integer and number != int(number):
        raise bad
    if rule.low is not None and (number < rule.low or (number == rule.low and not rule.low_inclusive)):
        raise bad
    if rule.high is not None and number > rule.high:
        raise bad
    return value


def check_fields(obj: Any, rules: dict[str, Rule], where: str = "") -> None:
    """Check the attributes named in ``rules`` (dotted names reach into nested configs)."""
    for name, rule in rules.items():
        value = obj
        for part in name.split("."):
            value = getattr(value, part)
        check(f"{where}{name}", value, rule)


def cli_type(rule: Rule) -> Callable[[str], int | float]:
    """An ``argparse`` type that parses a number and checks it against ``rule``."""

    def parse(text: str) -> int | float:
        try:
            value = int(text) if rule.integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {rule.describe()}, got {text.strip()!r}") from None
        try:
            return check("value", value, rule)
        except ConfigurationError:
            raise argparse.ArgumentTypeError(f"expected {rule.describe()}, got {text.strip()!r}") from None

    parse.__name__ = "integer" if rule.integer else "number"
    return parse
