"""The ``pc-drake`` command line, run in-process (and once as a real process).

Every bad input must end in exit status 2 and exactly one line on stderr, never a
traceback.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from pc_drake.cli import main
from pc_drake.paths import SYSTEMS_DIR

from conftest import BUILTIN_SCENES

pytestmark = pytest.mark.integration  # end to end: outside the fast subset (-m "not slow and not integration")


def run_cli(capsys, *argv: str):
    """``(exit status, stdout, stderr)`` of ``pc-drake ARGV``."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def assert_clean_error(code: int, out: str, err: str, command: str, *needles: str) -> None:
    assert code == 2, (code, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"pc-drake {command}: error: "), err
    assert "Traceback" not in err
    assert out == ""
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


# ---------------------------------------------------------------------- good
def test_scenes_lists_all_builtin_scenes(capsys):
    code, out, _ = run_cli(capsys, "scenes")
    assert code == 0
    rows = out.strip().splitlines()[1:]
    assert sorted(r.split()[0] for r in rows) == sorted(BUILTIN_SCENES)

    code, out, _ = run_cli(capsys, "scenes", "--json")
    assert code == 0
    table = {row["name"]: row for row in json.loads(out)}
    assert sorted(table) == sorted(BUILTIN_SCENES)
    assert table["arm4_crafted"]["dof"] == 4 and table["arm6_crafted"]["dof"] == 6
    assert table["ur5_single_cabinet"]["robot"] == "ur5" and table["ur5_single_cabinet"]["dof"] == 6


@pytest.mark.parametrize("name", BUILTIN_SCENES)
def test_check_json(capsys, scene_by_name, name):
    scene = scene_by_name(name)
    q = scene.from_normalized([0.1 * (-1) ** k for k in range(scene.dof)])
    code, out, err = run_cli(capsys, "check", name, "--q", *[repr(float(v)) for v in q], "--json")
    assert code == 0, err
    result = json.loads(out)
    assert result["scene"] == name
    assert result["q"] == pytest.approx(list(q), abs=1e-12)
    clear = scene.clearance(q)
    assert result["free"] == scene.is_free(q)
    assert result["environment_clearance_m"] == pytest.approx(float(clear.environment[0]), abs=1e-9)
    assert result["self_clearance_m"] == pytest.approx(float(clear.self[0]), abs=1e-9)
    assert result["in_contact"] == bool(clear.environment[0] < 0 or clear.self[0] < 0)
    assert result["d_min_m"] == scene.d_min
    assert result["speed"] == pytest.approx(float(scene.speed(q)[0]), abs=1e-9)


@pytest.mark.parametrize("q", [["-0.1", "0.2", "0.3", "-0.4"], ["0.2,-0.1", "0.3", "-0.4"], ["=-0.1,0.2,0.3,-0.4"]])
def test_check_accepts_commas_and_negative_numbers(capsys, q):
    args = ["--q" + q[0], *q[1:]] if q[0].startswith("=") else ["--q", *q]
    code, out, err = run_cli(capsys, "check", "arm4_crafted", *args, "--json")
    assert code == 0, err
    assert sorted(json.loads(out)["q"]) == sorted([-0.1, 0.2, 0.3, -0.4])


def test_check_accepts_a_comma_list_starting_negative(capsys):
    code, out, err = run_cli(capsys, "check", "arm4_crafted", "--q", "-0.1,0.2,0.3,-0.4", "--json")
    assert code == 0, err
    assert json.loads(out)["q"] == [-0.1, 0.2, 0.3, -0.4]


def test_check_prints_a_summary_line(capsys):
    code, out, err = run_cli(capsys, "check", "arm4_crafted", "--q", "0", "0.5", "0", "0")
    assert code == 0, err
    assert out.startswith("arm4_crafted: ") and "speed S* = " in out


def test_check_accepts_a_scene_file_path(capsys):
    code, out, err = run_cli(capsys, "check", str(SYSTEMS_DIR / "arm4_crafted.yaml"), "--q", "0", "0", "0", "0", "--json")
    assert code == 0, err
    assert json.loads(out)["scene"] == "arm4_crafted"


@pytest.mark.parametrize("name", ["arm4_crafted", "ur5_single_cabinet"])
def test_view_writes_meshcat_html(capsys, tmp_path, name):
    html = tmp_path / "sub" / "view.html"
    code, out, err = run_cli(capsys, "view", name, "--html", str(html))
    assert code == 0, err
    assert str(html) in out
    text = html.read_text()
    assert "meshcat" in text.lower()
    assert html.stat().st_size > 100_000


# ----------------------------------------------------------------------- bad
@pytest.mark.parametrize(
    "argv, needles",
    [
        (["check", "nope", "--q", "0"], ["unknown scene 'nope'", "arm4_crafted"]),
        (["check", "arm4_crafted", "--q", "0", "0", "0"], ["4 values"]),
        (["check", "arm4_crafted", "--q", "0", "0", "0", "0", "0"], ["4 values"]),
        (["check", "arm4_crafted", "--q", "0", "0", "nan", "0"], ["NaN"]),
        (["check", "arm4_crafted", "--q", "0", "inf", "0", "0"], ["NaN or infinity"]),
        (["check", "arm4_crafted", "--q", "0", "0", "9", "0"], ["joint 2", "outside the planning box"]),
        (["check", "arm4_crafted", "--q", "0", "0", "x", "0"], ["expected numbers"]),
        (["check", "arm4_crafted", "--q", "0,0,0,0x"], ["expected numbers"]),
        (["check", "missing_file.yaml", "--q", "0"], ["not found"]),
        (["view", "nope", "--html", "unused.html"], ["unknown scene"]),
        (["view", "arm4_crafted", "--q", "0", "--html", "unused.html"], ["4 values"]),
        (["train", "arm4_crafted", "--set", "nope=1"], ["unknown training setting 'nope'"]),
        (["train", "arm4_crafted", "--set", "model.widht=1"], ["unknown training setting 'widht'", "width"]),
        (["train", "arm4_crafted", "--set", "model.width=wide"], ["model.width", "expected a int"]),
        (["train", "arm4_crafted", "--set", "lambda_m"], ["NAME=VALUE"]),
        (["train", "arm4_crafted", "--set", "model=1"], ["'model' must be a mapping"]),
    ],
)
def test_bad_inputs_exit_2_with_one_line(capsys, tmp_path, monkeypatch, argv, needles):
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(capsys, *argv)
    assert_clean_error(code, out, err, argv[0], *needles)
    assert not (tmp_path / "unused.html").exists()


def _arm4_text() -> str:
    return (SYSTEMS_DIR / "arm4_crafted.yaml").read_text()


def _replace(old: str, new: str):
    def make() -> str:
        text = _arm4_text()
        assert old in text, old
        return text.replace(old, new)

    return make


MALFORMED = {
    "bad_yaml": (lambda: "robot: [\n  model_instance: arm4\n", ["not valid YAML"]),
    "unknown_top_key": (lambda: _arm4_text() + "colour: red\n", ["unknown top-level key", "colour"]),
    "unknown_planning_key": (_replace("  d_max: 0.1\n", "  d_max: 0.1\n  dmax: 0.2\n"), ["planning", "dmax"]),
    "missing_model_file": (_replace("environments/crafted.sdf", "environments/no_such_file.sdf"),
                           ["could not load the directives", "no_such_file.sdf"]),
    "unknown_model_instance": (_replace("model_instance: arm4", "model_instance: arm9"), ["'arm9'", "not in the directives"]),
    "d_min_not_below_d_max": (_replace("d_min: 0.01", "d_min: 0.1"), ["d_min", "d_max"]),
    "negative_resolution": (_replace("path_resolution: 0.01", "path_resolution: -0.01"), ["path_resolution"]),
    "no_directives": (lambda: "robot: {model_instance: arm4}\n", ["directives"]),
    "not_a_mapping": (lambda: "- 1\n- 2\n", ["mapping"]),
    "box_wrong_length": (_replace("  d_min: 0.01\n", "  q_min: [0, 0]\n  q_max: [1, 1]\n  d_min: 0.01\n"), ["4 entries"]),
    "box_outside_limits": (_replace("  d_min: 0.01\n", "  q_min: [-9, -1, -1, -1]\n  q_max: [1, 1, 1, 1]\n  d_min: 0.01\n"),
                           ["joint limits"]),
    "unknown_directive": (lambda: "robot: {model_instance: arm4}\ndirectives: [{bogus: {name: f}}]\n",
                          ["could not load the directives"]),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_scene_file_exits_2_with_one_line(capsys, tmp_path, case):
    make, needles = MALFORMED[case]
    path = tmp_path / f"{case}.yaml"
    path.write_text(make())
    code, out, err = run_cli(capsys, "check", str(path), "--q", "0", "0", "0", "0")
    assert_clean_error(code, out, err, "check", *needles)


@pytest.mark.parametrize(
    "case, content",
    [
        # Drake's directive validation fails with a DRAKE_DEMAND, which pydrake raises as SystemExit.
        pytest.param("directive_without_file", "robot: {model_instance: a}\ndirectives: [{add_model: {name: a}}]\n",
                     id="directive_without_file"),
        pytest.param("not_utf8", b"\xff\xfe\x00robot", id="not_utf8"),
    ],
)
def test_malformed_scene_file_drake_and_encoding(capsys, tmp_path, case, content):
    path = tmp_path / f"{case}.yaml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    code, out, err = run_cli(capsys, "check", str(path), "--q", "0")
    assert_clean_error(code, out, err, "check")


def test_view_to_an_unwritable_path_exits_2(capsys, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    code, out, err = run_cli(capsys, "view", "arm4_crafted", "--html", str(blocker / "view.html"))
    assert_clean_error(code, out, err, "view")


def test_module_entry_point_exits_2_without_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "pc_drake.cli", "check", "nope", "--q", "0"],
        capture_output=True, text=True, timeout=120, cwd=Path(__file__).resolve().parents[1],
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "unknown scene 'nope'" in proc.stderr
    assert proc.stdout == ""


def test_console_script_exits_2_without_traceback():
    script = Path(sys.executable).with_name("pc-drake")
    if not script.exists():
        pytest.skip("the pc-drake console script is not installed beside this interpreter")
    proc = subprocess.run([str(script), "check", "arm4_crafted", "--q", "0", "nan", "0", "0"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "NaN" in proc.stderr


def test_parse_setting_builds_the_override_the_training_config_reads(scene_by_name):
    from pc_drake.cli import merge_settings, parse_setting
    from pc_drake.training.config import train_config_for

    assert parse_setting("model.fourier_scale = 6") == {"model": {"fourier_scale": "6"}}
    overrides: dict = {}
    for item in ("lambda_m=0.1", "model.fourier_scale=6", "model.smooth_symmetric=true"):
        merge_settings(overrides, parse_setting(item))
    config = train_config_for(scene_by_name("arm4_crafted"), "pc", overrides)
    assert config.lambda_m == 0.1 and config.model.fourier_scale == 6.0 and config.model.smooth_symmetric is True
    assert config.model.width == 64  # untouched defaults stay



def test_a_warm_start_gets_its_own_budget_and_a_share_of_the_pairs(scene_by_name, tmp_path):
    """Where the command is silent, --init means WARM_START's budget and its share of the pairs;
    what the user sets stays, and a resumed run keeps its own settings."""
    from pc_drake.cli.training import DEFAULT_TRAIN_MINUTES, resolve_budget
    from pc_drake.training.config import WARM_START, train_config_for

    scene = scene_by_name("arm4_crafted")
    full = train_config_for(scene, "pc").data.num_pairs

    def resolve(overrides=None, **kw):
        args = {"minutes": None, "steps": None, "resume": False, "warm": True, **kw}
        given = dict(overrides or {})
        minutes, out, notes = resolve_budget(scene, "pc", given, **args)
        assert given == dict(overrides or {})  # the caller's overrides are not changed
        return minutes, train_config_for(scene, "pc", out).data.num_pairs, notes

    minutes, pairs, notes = resolve()
    assert minutes == WARM_START.minutes and pairs == round(WARM_START.pairs_share * full) < full
    assert any("warm start" in n for n in notes)
    assert resolve({"data": {"num_pairs": 5000}})[:2] == (WARM_START.minutes, 5000)
    assert resolve(minutes=7.0)[:2] == (7.0, pairs)
    assert resolve(steps=10)[:2] == (None, pairs)
    assert resolve({"minutes": 3})[:2] == (None, pairs)  # a budget in the overrides is the trainer's to read
    assert resolve(resume=True)[:2] == (None, pairs)  # a resumed warm start keeps its pairs, not a budget
    assert resolve(resume=True, warm=False)[:2] == (None, full)
    assert resolve(warm=False)[:2] == (DEFAULT_TRAIN_MINUTES, full)
    assert resolve(warm=False, minutes=2.0) == (2.0, full, [])
    # the scene file's pairs stay, also when a method's section holds other data settings
    from pc_drake.scene import Scene

    own = tmp_path / "arm4_own.yaml"
    own.write_text((SYSTEMS_DIR / "arm4_crafted.yaml").read_text()
                   + "\ntraining:\n  data: {num_pairs: 5000}\n  methods: {pc: {data: {seed: 3}}}\n")
    minutes, out, _ = resolve_budget(Scene.load(own), "pc", {}, minutes=None, steps=None, resume=False, warm=True)
    assert minutes == WARM_START.minutes and train_config_for(Scene.load(own), "pc", out).data.num_pairs == 5000
    import argparse

    from pc_drake.cli.training import _train_arguments

    parser = argparse.ArgumentParser()
    _train_arguments(parser)
    helps = {a.dest: a.help for a in parser._actions}
    assert f"{WARM_START.minutes:g} with --init" in helps["minutes"]
    assert f"{WARM_START.minutes:g}-minute budget and {WARM_START.pairs_share:.0%}" in helps["init"].replace("%%", "%")


def test_train_many_tasks_get_the_budget_of_pc_drake_train(scene_by_name, tmp_path, capsys):
    """train-many --init warm-starts each task with WARM_START's budget and pairs share, like train."""
    from pc_drake.cli.training import resolve_budget, task_budget
    from pc_drake.cluster.train_many import plan_tasks
    from pc_drake.training.config import WARM_START

    options = {"minutes": None, "steps": None, "overrides": {"seed": 3}, "speeds": "exact"}
    tasks, failed = plan_tasks(["arm4_crafted"], ["pc", "ntfields"], out_dir=str(tmp_path / "m"),
                               runs_dir=str(tmp_path / "r"), options=options,
                               options_for=task_budget(resume=False, warm=True))
    assert not failed and len(tasks) == 2
    scene = scene_by_name("arm4_crafted")
    for task in tasks:
        minutes, overrides, _ = resolve_budget(scene, task.method, {"seed": 3}, minutes=None, steps=None,
                                               resume=False, warm=True)
        assert task.options["minutes"] == minutes == WARM_START.minutes
        assert task.options["overrides"] == overrides and overrides["data"]["num_pairs"] > 0
        assert task.options["speeds"] == "exact"
    assert "arm4_crafted pc: warm start" in capsys.readouterr().out
    assert options["overrides"] == {"seed": 3}  # the shared options are not changed
    plain, _ = plan_tasks(["arm4_crafted"], ["pc"], out_dir=str(tmp_path / "m"), runs_dir=str(tmp_path / "r"),
                          options={**options, "minutes": 2.0}, options_for=task_budget(resume=False, warm=False))
    assert plain[0].options["minutes"] == 2.0 and plain[0].options["overrides"] == {"seed": 3}

def test_parse_vector():
    from pc_drake.cli import parse_vector
    from pc_drake.errors import ConfigurationError

    assert parse_vector(["0.1,0.2", "0.3"]).tolist() == [0.1, 0.2, 0.3]
    assert parse_vector(["0.1 -2e-1"]).tolist() == [0.1, -0.2]
    assert math.isnan(parse_vector(["nan"])[0])  # rejected later, by validate_q
    with pytest.raises(ConfigurationError):
        parse_vector(["one"])
    with pytest.raises(ConfigurationError):
        parse_vector(None)


def test_roadmap_command_builds_a_file_the_planner_loads(capsys, tmp_path, scene_by_name):
    from pc_drake.data.roadmap import load_roadmap

    out_file = tmp_path / "roadmap.npz"
    code, out, err = run_cli(capsys, "roadmap", "se2_line_fixed", "--nodes", "60", "--max-nodes", "100",
                             "--out", str(out_file))
    assert code == 0, err
    assert out.startswith(f"wrote {out_file}: 60 nodes")
    assert len(load_roadmap(out_file, scene_by_name("se2_line_fixed"))) == 60


def test_roadmap_complete_checks_what_a_budgeted_build_left(capsys, tmp_path, scene_by_name):
    from pc_drake.data.roadmap import load_roadmap

    out_file = tmp_path / "roadmap.npz"
    code, _, err = run_cli(capsys, "roadmap", "se2_line_cluttered", "--nodes", "150", "--max-nodes", "150",
                           "--minutes", "1e-6", "--out", str(out_file))
    assert code == 0, err
    scene = scene_by_name("se2_line_cluttered")
    lazy = load_roadmap(out_file, scene)
    assert lazy.info["unchecked_edges"] > 0
    code, out, err = run_cli(capsys, "roadmap", "se2_line_cluttered", "--complete", "--out", str(out_file))
    assert code == 0, err
    assert out.startswith(f"wrote {out_file}: 150 nodes") and "not checked yet" not in out
    done = load_roadmap(out_file, scene)
    assert done.info["unchecked_edges"] == 0 and done.info["edges"] <= lazy.info["edges"]


@pytest.mark.parametrize("argv, needle", [
    (["roadmap", "se2_line_fixed", "--nodes", "1"], "--nodes must be at least 2"),
    (["roadmap", "se2_line_fixed", "--out", "roadmap.txt"], "--out must name a .npz file"),
    (["roadmap", "no_such_scene"], "no_such_scene"),
    (["roadmap", "se2_line_fixed", "--complete", "--nodes", "50"], "do not apply"),
    (["roadmap", "se2_line_fixed", "--complete", "--out", "no_such_dir/roadmap.npz"], "no roadmap at"),
])
def test_roadmap_bad_inputs_exit_2(capsys, argv, needle):
    assert_clean_error(*run_cli(capsys, *argv), "roadmap", needle)


def test_plan_with_a_roadmap_of_another_scene_version_exits_2(capsys, tmp_path):
    import shutil

    from pc_drake.paths import SHIPPED_MODELS_DIR as MODELS_DIR

    # a model copied beside a roadmap built for another scene: the planner refuses it in one line
    shutil.copy(MODELS_DIR / "se2_line_fixed" / "pc.pt", tmp_path / "pc.pt")
    code, _, err = run_cli(capsys, "roadmap", "se2_triangle_fixed", "--nodes", "40", "--max-nodes", "60",
                           "--out", str(tmp_path / "roadmap.npz"))
    assert code == 0, err
    assert_clean_error(*run_cli(capsys, "plan", "se2_line_fixed", "--model", str(tmp_path / "pc.pt"),
                                "--start", "-0.3", "-0.3", "0", "--goal", "0.3", "0.3", "0"),
                       "plan", "another version of scene")


@pytest.mark.parametrize("argv,expected", [([], 15.0), (["--minutes", "3"], 3.0), (["--steps", "10"], None),
                                           (["--set", "minutes=4"], None), (["--resume"], None)])
def test_train_has_a_default_budget(capsys, monkeypatch, argv, expected):
    """Without --minutes or --steps (on the command line or in the scene file) a training is bounded."""
    import pc_drake.pipeline as pipeline
    from pc_drake.errors import PcDrakeError

    seen = {}

    def spy(scene, method, **kwargs):
        seen.update(kwargs)
        raise PcDrakeError("stopped before training")

    monkeypatch.setattr(pipeline, "train", spy)
    code, out, err = run_cli(capsys, "train", "arm4_crafted", *argv)
    assert code == 2 and "stopped before training" in err
    assert seen["minutes"] == expected
    assert ("15-minute budget" in out) == (expected == 15.0 and not argv)


def test_a_scene_files_own_budget_wins_over_the_default(capsys, monkeypatch, tmp_path):
    import pc_drake.pipeline as pipeline
    from pc_drake.errors import PcDrakeError

    seen = {}

    def spy(scene, method, **kwargs):
        seen.update(kwargs)
        raise PcDrakeError("stopped before training")

    monkeypatch.setattr(pipeline, "train", spy)
    path = tmp_path / "budget.yaml"
    path.write_text(_arm4_text().rstrip("\n") + "\ntraining:\n  methods:\n    pc: {minutes: 2}\n")
    code, out, err = run_cli(capsys, "train", str(path))
    assert code == 2 and seen["minutes"] is None and "budget" not in out


def test_the_cli_names_every_training_and_benchmark_method():
    """The parser names the methods without loading torch; these lists must stay those of the registries."""
    from pc_drake.benchmark import METHODS as BENCH
    from pc_drake.cli.benchmarks import BENCH_METHODS
    from pc_drake.cli.training import TRAIN_METHODS
    from pc_drake.training.config import METHODS as TRAIN
    from pc_drake.training.objectives import OBJECTIVES

    assert tuple(TRAIN_METHODS) == tuple(TRAIN) and set(OBJECTIVES) == set(TRAIN)
    assert tuple(BENCH_METHODS) == tuple(BENCH)
