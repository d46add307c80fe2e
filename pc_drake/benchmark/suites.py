"""Declared benchmark suites (``benchmarks/suites.yaml``) and their resumable runner.

A suite names scenes, methods, a pair set (pairs, seed), the sampling planners' time limit and
where each scene's table goes. ``run_suite`` runs ``run_benchmark`` per scene with a run folder of
its own (``runs/suites/<suite>/<scene>``: a killed run resumes where it stopped) and writes the
table as JSON, Markdown and a plot. With ``methods``, only those are planned and the table's other
methods are carried over from the table already at the output (``run_benchmark``'s ``reuse``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from pc_drake.benchmark.harness import run_benchmark
from pc_drake.benchmark.methods import METHODS
from pc_drake.benchmark.tables import plot_results, to_markdown
from pc_drake.errors import ConfigurationError
from pc_drake.files import write_json_atomic, write_text_atomic
from pc_drake.paths import DATA_HOME, REPO_ROOT, SOURCE_CHECKOUT
from pc_drake.scene import list_scenes
from pc_drake.settings import COUNT, NON_NEGATIVE_INT, OPTIONAL_COUNT, POSITIVE, check_fields

__all__ = ["Suite", "SUITES_FILE", "load_suites", "run_suite"]

SUITES_FILE = REPO_ROOT / "benchmarks" / "suites.yaml"


@dataclass
class Suite:
    """One declared suite (see ``benchmarks/suites.yaml``)."""

    name: str
    scenes: list[str]
    methods: list[str]
    output: str
    """Table path without suffix, ``{scene}`` filled in; relative to the repository."""
    pairs: int = 100
    seed: int = 12345
    time_limit: float = 5.0
    first: int | None = None
    description: str = ""
    extra: dict = field(default_factory=dict)

    def validate(self) -> None:
        where = f"{SUITES_FILE.name}: suite {self.name!r}:"
        check_fields(self, {"pairs": COUNT, "seed": NON_NEGATIVE_INT, "time_limit": POSITIVE, "first": OPTIONAL_COUNT},
                     f"{where} ")
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown or not self.methods:
            raise ConfigurationError(f"{where} methods must be some of {', '.join(METHODS)}, got {unknown or 'none'}")
        missing = [s for s in self.scenes if s not in list_scenes()]
        if missing or not self.scenes:
            raise ConfigurationError(f"{where} unknown scenes {missing or 'none'}")
        if "{scene}" not in self.output:
            raise ConfigurationError(f"{where} output must contain {{scene}}, got {self.output!r}")
        if self.first is not None and self.first > self.pairs:
            raise ConfigurationError(f"{where} first ({self.first}) must not exceed pairs ({self.pairs})")
        if self.extra:
            raise ConfigurationError(f"{where} unknown keys {sorted(self.extra)}")

    def table(self, scene: str) -> Path:
        return REPO_ROOT / self.output.format(scene=scene)


def load_suites(path: str | Path = SUITES_FILE) -> dict[str, Suite]:
    """The suites of a suites file, validated (a bad entry is a one-line ``ConfigurationError``)."""
    if not SOURCE_CHECKOUT and Path(path) == SUITES_FILE:
        raise ConfigurationError("the declared suites (benchmarks/suites.yaml) and their tables live in the source "
                                 "repository: run bench-suite from a checkout, or pass --file")
    import yaml

    try:
        raw = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigurationError(f"cannot read the suites file {path}: {str(exc).splitlines()[0]}") from None
    if not isinstance(raw, dict):
        raise ConfigurationError(f"{path}: expected a mapping of suite names to suites")
    known = {"scenes", "methods", "output", "pairs", "seed", "time_limit", "first", "description"}
    suites = {}
    for name, body in raw.items():
        if not isinstance(body, dict):
            raise ConfigurationError(f"{path}: suite {name!r} must be a mapping")
        suite = Suite(name=str(name), **{k: v for k, v in body.items() if k in known},
                      extra={k: v for k, v in body.items() if k not in known})
        suite.validate()
        suites[suite.name] = suite
    return suites


def run_suite(suite: Suite, *, scenes: list[str] | None = None, methods: list[str] | None = None,
              progress: bool = True, run_root: str | Path | None = None) -> list[Path]:
    """Run ``suite`` (or only ``scenes`` / ``methods`` of it); returns the tables written (.json)."""
    if not SOURCE_CHECKOUT:  # its tables belong to the repository, never to an installed package
        raise ConfigurationError("bench-suite writes the repository's benchmark tables: run it from a source "
                                 "checkout (pc-drake bench writes a table anywhere: --json, --markdown)")
    chosen_scenes = scenes or suite.scenes
    chosen_methods = methods or suite.methods
    bad = [s for s in chosen_scenes if s not in suite.scenes] + [m for m in chosen_methods if m not in suite.methods]
    if bad:
        raise ConfigurationError(f"suite {suite.name!r} has no {', '.join(bad)} (scenes: {', '.join(suite.scenes)}; "
                                 f"methods: {', '.join(suite.methods)})")
    root = Path(run_root) if run_root is not None else DATA_HOME / "runs" / "suites" / suite.name
    written = []
    for scene in chosen_scenes:
        table = suite.table(scene)
        json_path = table.with_suffix(".json")
        reuse = json_path if methods and json_path.is_file() else None
        result = run_benchmark(scene, chosen_methods, pairs=suite.pairs, seed=suite.seed, time_limit=suite.time_limit,
                               run_dir=root / scene, first=suite.first, reuse=reuse, progress=progress)
        table.parent.mkdir(parents=True, exist_ok=True)
        write_json_atomic(json_path, result, indent=1)
        write_text_atomic(table.with_suffix(".md"), to_markdown(result))
        plot_results(result, table.with_suffix(".png"))
        written.append(json_path)
    return written
