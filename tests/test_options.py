"""Every numeric option, on the command line and in the Python configs, refuses 0 (where it must be
positive), negative numbers, NaN and infinity with a one-line error, never a traceback."""

from __future__ import annotations

import argparse
import math

import pytest

from pc_drake.cli import build_parser, main
from pc_drake.errors import PcDrakeError
from pc_drake.planning import PlannerConfig
from pc_drake.sadf.train import SADFTrainConfig
from pc_drake.settings import COUNT, NON_NEGATIVE_INT, POSITIVE, Rule, check
from pc_drake.training import train_config_for
from pc_drake.training.config import _RULES

REQUIRED = {"check": ["--q", "0", "0", "0", "0"], "plan": ["--start", "0", "0", "0", "0", "--goal", "0", "0", "0", "0"],
            "view": ["--html", "x.html"]}
POSITIONAL = {"cell": "0"}
"""The positional argument where it is not a scene (the cell's seed)."""


def _numeric_options():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for command, p in sub.choices.items():
        for action in p._actions:
            if action.type in (int, float):
                raise AssertionError(f"{command} {action.option_strings}: a bare int/float type skips the checks")
            if action.option_strings and getattr(action.type, "__name__", "") in ("integer", "number"):
                yield command, action.option_strings[-1], action.type.__name__ == "integer"


OPTIONS = list(_numeric_options())


def test_the_cli_has_numeric_options():
    assert ("bench", "--threads", True) in OPTIONS and ("train", "--minutes", False) in OPTIONS


@pytest.mark.parametrize("command,option,integer", OPTIONS, ids=[f"{c} {o}" for c, o, _ in OPTIONS])
@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "-inf", "1.5", "x"])
def test_bad_numbers_are_one_line_errors(command, option, integer, value, capsys):
    zero_ok = option in ("--seed", "--nodes", "--pocket-escape")
    if (value == "0" and zero_ok) or (value == "1.5" and not integer):
        pytest.skip("a valid value")
    with pytest.raises(SystemExit) as info:
        main([command, POSITIONAL.get(command, "arm4_crafted"), option, value, *REQUIRED.get(command, [])])
    err = capsys.readouterr().err.strip().splitlines()
    assert info.value.code == 2 and err[-1].startswith(f"pc-drake {command}: error: argument {option}")


@pytest.mark.parametrize("field,value", [("alpha", math.nan), ("alpha", 0.0), ("tol", -1.0), ("max_iters", 0),
                                         ("patience", math.inf), ("global_candidates", -1), ("seed", -3),
                                         ("adaptive_time_limit", math.nan), ("numpy_max_batch", 0),
                                         ("rounds", [[5, math.nan]]), ("rounds", [[0, 0.1]]), ("backend", "gpu")])
def test_planner_config_refuses_bad_numbers(field, value):
    with pytest.raises(PcDrakeError, match=field) as info:
        PlannerConfig(**{field: value})
    assert "\n" not in str(info.value)


def _set(name: str, value) -> dict:
    head, *rest = name.split(".")
    return {head: _set(".".join(rest), value)} if rest else {head: value}


@pytest.mark.parametrize("name", sorted(_RULES))
def test_training_settings_refuse_bad_numbers(arm4, name):
    rule = _RULES[name]
    bad = [math.nan, math.inf, -1] + ([0] if rule.low == 0 and not rule.low_inclusive or rule.low == 1 else [])
    for value in bad:
        with pytest.raises(PcDrakeError, match=name.split(".")[-1]):
            train_config_for(arm4, "pc", _set(name, value))


@pytest.mark.parametrize("field", ["configs", "steps", "minutes", "lr", "threads", "seed", "influence"])
def test_sadf_settings_refuse_bad_numbers(field):
    for value in (math.nan, math.inf, -1):
        config = SADFTrainConfig(**{field: value})
        with pytest.raises(PcDrakeError, match=field):
            config.validate()


def test_check_rules():
    assert check("n", 3, COUNT) == 3 and check("seed", 0, NON_NEGATIVE_INT) == 0 and check("x", 0.5, POSITIVE) == 0.5
    for value, rule in ((True, COUNT), (1 + 2j, POSITIVE), ("3", COUNT), (None, COUNT), (2.5, COUNT),
                        (1.5, Rule(low=0, high=1))):
        with pytest.raises(PcDrakeError):
            check("v", value, rule)


@pytest.mark.parametrize("make", [
    lambda v: __import__("pc_drake.data.roadmap", fromlist=["x"]).RoadmapConfig(neighbors=v).validate(),
    lambda v: __import__("pc_drake.data.roadmap", fromlist=["x"]).RoadmapConfig(minutes=v).validate(),
    lambda v: __import__("pc_drake.planning.roadmap_route", fromlist=["x"]).RouteConfig(attach=v),
    lambda v: __import__("pc_drake.data.anchors", fromlist=["x"]).AnchorConfig(pairs=v),
    lambda v: __import__("pc_drake.execution.timing", fromlist=["x"]).TimingConfig(acceleration=v),
    lambda v: __import__("pc_drake.execution.simulation", fromlist=["x"]).SimulationConfig(time_step=v),
], ids=["roadmap.neighbors", "roadmap.minutes", "route.attach", "anchors.pairs", "timing.acceleration",
        "simulation.time_step"])
@pytest.mark.parametrize("value", [0, -1, math.nan, math.inf])
def test_other_configs_refuse_bad_numbers(make, value):
    with pytest.raises(PcDrakeError) as info:
        make(value)
    assert "\n" not in str(info.value)
