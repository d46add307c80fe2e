"""A regular (non-editable) install works: a wheel built from this tree (through an sdist), installed into a fresh
virtualenv, finds every built-in scene and shipped model from inside the package, plans, and writes
what it trains to the user's data home, never into the installed package."""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.integration

CHECK = r"""
import json, sys
from pathlib import Path
import numpy as np
import pc_drake, pc_drake.paths as paths
from pc_drake.scene import Scene, list_scenes
from pc_drake.planning import PlannerConfig, TimeFieldPlanner
from pc_drake.model.io import default_model_path, model_output_path

out = {"package": pc_drake.__file__, "checkout": paths.SOURCE_CHECKOUT, "shipped": str(paths.SHIPPED_ROOT),
       "home": str(paths.DATA_HOME), "scenes": [], "plans": {}}
for name in list_scenes():
    Scene.load(name)
    out["scenes"].append(name)
for name in ("arm4_crafted", "ur5_single_cabinet"):
    scene = Scene.load(name)
    out["model"] = str(default_model_path(scene, "pc"))
    out["write"] = str(model_output_path(scene, "pc"))
    planner = TimeFieldPlanner.load(scene, config=PlannerConfig(backend="numpy"))
    qs, qg = scene.sample_pairs(3, np.random.default_rng(0))
    out["plans"][name] = [bool(planner.plan(a, b).success) for a, b in zip(qs, qg)]
print("RESULT " + json.dumps(out))
"""


def _run(cmd, **kw):
    done = subprocess.run(cmd, capture_output=True, text=True, **kw)
    assert done.returncode == 0, f"{cmd[:3]} failed:\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    return done


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(python, pc-drake script, environment) of a fresh virtualenv holding the built wheel; its
    dependencies come from this interpreter's site-packages (a path entry: their own .pth hooks,
    this checkout's editable finder among them, are not run)."""
    root = tmp_path_factory.mktemp("wheel")
    # built from a copy: an in-tree build would leave build/ here, and stale files in it would travel
    source = root / "source"
    shutil.copytree(REPO, source, ignore=shutil.ignore_patterns(".git", ".venv", "runs", "build", "cache", "*.egg-info",
                                                                "__pycache__", ".pytest_cache"))
    # through an sdist, as `python -m build` does: the wheel built from it has the shipped data only if
    # the sdist carried it (MANIFEST.in)
    _run([sys.executable, "setup.py", "-q", "sdist", "-d", str(root / "sdist")], cwd=source)
    sdist = next((root / "sdist").glob("pc_drake-*.tar.gz"))
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(root / "dist"),
          str(sdist)])
    wheel = next((root / "dist").glob("pc_drake-*.whl"))
    env_dir = root / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    python = env_dir / "bin" / "python"
    _run([str(python), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)])
    purelib = _run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip()
    deps = [p for p in site.getsitepackages() if Path(p).is_dir()]
    (Path(purelib) / "pc_drake_test_deps.pth").write_text("\n".join(deps) + "\n")
    home = root / "home"
    home.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PC_DRAKE_HOME", "XDG_DATA_HOME")}
    env.update(HOME=str(home), PC_DRAKE_CACHE=os.environ.get("PC_DRAKE_CACHE", str(Path.home() / ".cache" / "pc_drake")))
    return python, env_dir / "bin" / "pc-drake", env, Path(purelib), home


def test_wheel_finds_shipped_scenes_and_models(installed, tmp_path):
    python, _, env, purelib, home = installed
    done = _run([str(python), "-c", CHECK], cwd=tmp_path, env=env)
    out = json.loads(next(line for line in done.stdout.splitlines() if line.startswith("RESULT "))[7:])
    package = Path(out["package"]).parent
    assert package == purelib / "pc_drake", out["package"]  # the installed copy, not this checkout
    assert not out["checkout"]
    assert Path(out["shipped"]) == package / "_shipped"
    assert sorted(out["scenes"]) == sorted(p.stem for p in (REPO / "systems").glob("*.yaml"))
    assert Path(out["model"]) == package / "_shipped" / "models" / "ur5_single_cabinet" / "pc.pt"  # the shipped model
    assert Path(out["write"]).is_relative_to(home / ".local" / "share" / "pc_drake")
    assert all(len(v) == 3 for v in out["plans"].values()) and any(any(v) for v in out["plans"].values())


def test_wheel_writes_to_the_data_home(installed, tmp_path):
    python, script, env, purelib, home = installed
    before = {p for p in (purelib / "pc_drake").rglob("*") if "__pycache__" not in p.parts}
    done = _run([str(script), "roadmap", "arm4_crafted", "--nodes", "40"], cwd=tmp_path, env=env)
    written = home / ".local" / "share" / "pc_drake" / "models" / "arm4_crafted" / "roadmap.npz"
    assert written.is_file(), done.stdout
    after = {p for p in (purelib / "pc_drake").rglob("*") if "__pycache__" not in p.parts}
    assert after == before  # nothing written into the installed package
    done = _run([str(script), "scenes"], cwd=tmp_path, env=env)
    assert "ur5_single_cabinet" in done.stdout
    # the repository's benchmark suites are not part of an installed package: one line, status 2
    refused = subprocess.run([str(script), "bench-suite", "--list"], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert refused.returncode == 2 and "source repository" in refused.stderr and len(refused.stderr.strip().splitlines()) == 1
