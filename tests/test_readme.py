"""The README's commands run: every `pc-drake` line of its (and docs/') shell blocks parses with the real CLI
and names a real scene; the quick ones (scenes, check, view, plan, demo) run to completion from a
scratch folder, and its Python example runs as written."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from pc_drake.cli import build_parser, main
from pc_drake.scene import Scene

pytestmark = pytest.mark.integration  # end to end: outside the fast subset (-m "not slow and not integration")

README = Path(__file__).resolve().parents[1] / "README.md"
RUN = {"scenes", "check", "view", "plan", "demo"}


def _blocks(language: str, path: Path = README) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", path.read_text(), flags=re.S)


def _drop_optional(text: str) -> str:
    while True:  # innermost [...] groups first
        shorter = re.sub(r"\s*\[[^\[\]]*\]", "", text)
        if shorter == text:
            return text
        text = shorter


def readme_commands(path: Path = README) -> list[list[str]]:
    """Each `pc-drake ...` line of a Markdown file's bash blocks as argv (optional [...] parts left
    out, the first of `a|b` alternatives taken, comments and shell redirections stripped)."""
    out = []
    for block in _blocks("bash", path):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("#")[0].strip()
            line = re.sub(r"\s*>\s*\S+(\s+2>&1)?\s*&?\s*$", "", line)
            line = re.sub(r"^(nohup\s+)?(\.venv/bin/)?", "", line)
            if not line.startswith("pc-drake "):
                continue
            tokens = [t.split("|")[0] for t in shlex.split(_drop_optional(line))[1:]]
            out.append(tokens)
    return out


COMMANDS = readme_commands()
DOC_COMMANDS = [argv for doc in sorted((README.parent / "docs").glob("*.md")) for argv in readme_commands(doc)]


def test_the_readme_shows_commands():
    assert {argv[0] for argv in COMMANDS} >= {"scenes", "check", "view", "train", "plan", "roadmap", "train-sadf",
                                              "demo", "bench", "bench-suite", "train-many"}


@pytest.mark.parametrize("argv", COMMANDS + DOC_COMMANDS, ids=[" ".join(a)[:60] for a in COMMANDS + DOC_COMMANDS])
def test_every_readme_command_parses_and_names_a_real_scene(argv):
    args = build_parser().parse_args(argv)
    for name in [getattr(args, "scene", None), *(getattr(args, "scenes", None) or [])]:
        if name:
            Scene.load(name)


@pytest.mark.parametrize("argv", [a for a in COMMANDS if a[0] in RUN], ids=lambda a: " ".join(a)[:60])
def test_quick_readme_commands_run(argv, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # outputs (out.html, demo.html) land in the scratch folder
    assert main(argv) == 0, capsys.readouterr().err


def test_readme_python_example_runs():
    (example,) = [b for b in _blocks("python") if "Scene.load(" in b]
    namespace: dict = {}
    exec(compile(example, str(README), "exec"), namespace)  # noqa: S102 - the README's own code
    assert namespace["result"].success and namespace["scene"].check_path(namespace["result"].path).free
