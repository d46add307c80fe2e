"""The package's layers: no import cycles (function-local imports included) and no stage importing a
later one. Stages in data-flow order: base helpers -> scene -> sadf -> data -> model -> training ->
planning -> pipeline -> execution -> benchmark -> cluster -> cli."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "pc_drake"
BASE = {"errors", "paths", "files", "settings", "provenance", "figures"}
STAGES = ["base", "scene", "sadf", "data", "model", "training", "planning", "pipeline", "execution", "benchmark", "cluster",
          "cli"]


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _type_only(tree) -> set[int]:
    """The nodes under ``if TYPE_CHECKING:``: imports for annotations only, never run."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            out |= {id(sub) for child in node.body for sub in ast.walk(child)}
    return out


def _graph(type_only: bool = True) -> dict[str, set[str]]:
    """Module -> the package modules it imports (``type_only``: with the annotation-only ones)."""
    modules = _modules()
    edges: dict[str, set[str]] = defaultdict(set)
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        tree = ast.parse(path.read_text())
        skip = set() if type_only else _type_only(tree)
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    targets = [".".join(base + ([node.module] if node.module else []))]
                else:
                    targets = [node.module or ""]
                targets += [f"{targets[0]}.{a.name}" for a in node.names]  # "from pkg import module"
            else:
                continue
            for target in targets:
                while target not in modules and "." in target:
                    target = target.rsplit(".", 1)[0]
                if target in modules and target != name and target != "pc_drake":
                    edges[name].add(target)
    return edges


def _stage(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return "package"
    return "base" if parts[1] in BASE else parts[1]


def test_every_module_has_a_stage():
    unknown = {m for m in _modules() if _stage(m) not in STAGES and _stage(m) != "package"}
    assert not unknown, f"place these modules in a stage: {sorted(unknown)}"


def test_no_stage_imports_a_later_one():
    order = {s: i for i, s in enumerate(STAGES)}
    upward = [f"{a} -> {b}" for a, targets in _graph().items() for b in targets
              if _stage(a) in order and _stage(b) in order and order[_stage(b)] > order[_stage(a)]]
    assert not upward, upward


def test_no_import_cycles():
    """Imports that run (annotation-only ones under ``if TYPE_CHECKING:`` cannot form a cycle)."""
    edges = _graph(type_only=False)
    index, low, stack, on, cycles = {}, {}, [], set(), []

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(_modules()):
        if v not in index:
            visit(v)
    assert not cycles, cycles


def test_the_checks_catch_a_cycle_and_an_upward_import(tmp_path, monkeypatch):
    """The graph builder sees function-local imports: a scene module importing planning inside a
    function is both upward and (with planning importing scene) a cycle."""
    fake = tmp_path / "pc_drake"
    for rel in ("scene/__init__.py", "planning/__init__.py"):
        (fake / rel).parent.mkdir(parents=True, exist_ok=True)
        (fake / rel).write_text("")
    (fake / "__init__.py").write_text("")
    (fake / "scene" / "a.py").write_text("def f():\n    from pc_drake.planning import b\n")
    (fake / "planning" / "b.py").write_text("from pc_drake.scene.a import f\n")
    monkeypatch.setattr(__import__(__name__), "PACKAGE", fake)
    graph = _graph()
    assert "pc_drake.planning.b" in graph["pc_drake.scene.a"] and "pc_drake.scene.a" in graph["pc_drake.planning.b"]
    # an annotation-only import (if TYPE_CHECKING:) counts for the layers, not for the cycles
    (fake / "scene" / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                                         "    from pc_drake.planning.b import f\n")
    assert "pc_drake.planning.b" in _graph()["pc_drake.scene.c"]
    assert "pc_drake.planning.b" not in _graph(type_only=False).get("pc_drake.scene.c", set())


def test_result_records_are_keyword_only():
    """A record's fields are named where it is built (``PlanResult(success=..., path=...)``), so adding
    or reordering a field cannot shift the others silently."""
    import dataclasses
    import importlib

    records = {"planning.result": ["PlanResult"], "planning.descent": ["DescentResult"], "planning.evaluate": ["TestPairs"],
               "scene.path_check": ["PathCheck"], "scene.scene": ["Clearance"], "benchmark.method": ["MethodOutput"],
               "data.pairs": ["PairData"], "data.anchors": ["AnchorData", "DirectionData"], "data.band_walk": ["WalkStats"],
               "cluster.train_many": ["TaskOutcome"], "execution.simulation": ["ExecutionReport"],
               "execution.demo": ["DemoResult"], "execution.timing": ["TimedPath"]}
    for module, names in records.items():
        mod = importlib.import_module(f"pc_drake.{module}")
        for name in names:
            fields = dataclasses.fields(getattr(mod, name))
            assert all(f.kw_only for f in fields), f"{module}.{name} takes positional fields"
