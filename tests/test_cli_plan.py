"""`pc-drake plan` with the shipped arm4 model, and its bad inputs."""

import json

import numpy as np
import pytest
from conftest import colliding_and_free

from pc_drake.cli import main
from pc_drake.paths import SHIPPED_MODELS_DIR as MODELS_DIR

pytestmark = pytest.mark.skipif(not (MODELS_DIR / "arm4_crafted" / "pc.pt").exists(), reason="no shipped arm4 model")


def _run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def _fmt(q):
    return ",".join(f"{v:.6f}" for v in q)


def test_plan_json_plot_and_html(capsys, tmp_path, arm4):
    rng = np.random.default_rng(4)
    qs, qg = arm4.sample_pairs(1, rng)
    png, html = tmp_path / "slice.png", tmp_path / "plan.html"
    code, out, err = _run(capsys, "plan", "arm4_crafted", "--start", _fmt(qs[0]), "--goal", _fmt(qg[0]),
                          "--json", "--plot", str(png), "--html", str(html))
    result = json.loads(out)
    assert code == (0 if result["success"] else 1)
    assert set(result) >= {"success", "path", "length", "time_s", "replanned", "reason", "iterations"}
    path = np.asarray(result["path"])
    assert np.allclose(path[0], qs[0], atol=1e-5) and np.allclose(path[-1], qg[0], atol=1e-5)
    if result["success"]:
        assert arm4.check_path(path).free
    assert png.stat().st_size > 10_000 and "meshcat" in html.read_text()[:5000].lower()


@pytest.mark.parametrize("start, goal, message", [
    ("0,0,0", "0,0,0,0", "4 values"),
    ("0,0,0,nan", "0,0,0,0", "NaN"),
    ("0,0,0,9", "0,0,0,0", "outside the planning box"),
])
def test_plan_bad_input(capsys, start, goal, message):
    code, out, err = _run(capsys, "plan", "arm4_crafted", "--start", start, "--goal", goal)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_plan_start_in_collision_and_missing_model(capsys, arm4, tmp_path):
    q, free = colliding_and_free(arm4)
    code, out, err = _run(capsys, "plan", "arm4_crafted", "--start", _fmt(q), "--goal", _fmt(free))
    assert code == 2 and "start is in collision" in err
    code, out, err = _run(capsys, "plan", "arm4_crafted", "--start", _fmt(free), "--goal", _fmt(free),
                          "--model", str(tmp_path / "nope.pt"))
    assert code == 2 and "nope.pt" in err and "Traceback" not in err


def test_plan_gives_a_disconnected_query_up_unless_told_not_to(capsys):
    # ends that reach only different components of arm4's roadmap (from the benchmark's held-out pairs)
    start, goal = "1.241,-0.902,1.216,-1.455", "2.921,2.564,1.326,-1.093"
    code, out, _ = _run(capsys, "plan", "arm4_crafted", "--start", start, "--goal", goal)
    assert code == 1 and "start and goal reach different roadmap components" in out and "--no-fast-fail" in out
    assert "adaptive replanning skipped (fast fail)" in out
    code, out, _ = _run(capsys, "plan", "arm4_crafted", "--start", start, "--goal", goal, "--no-fast-fail", "--json")
    result = json.loads(out)
    assert result["failure"] != "start and goal reach different roadmap components" and result["replanned"]
    if result["success"]:
        assert result["stage"] != "straight"


def test_plan_takes_the_pocket_escape(capsys, arm4):
    rng = np.random.default_rng(9)
    qs, qg = arm4.sample_pairs(1, rng)
    code, out, _ = _run(capsys, "plan", "arm4_crafted", "--start", _fmt(qs[0]), "--goal", _fmt(qg[0]),
                        "--pocket-escape", "0.5", "--json")
    result = json.loads(out)
    assert code == (0 if result["success"] else 1)
    if result["success"]:
        assert arm4.check_path(np.asarray(result["path"])).free
