"""The README's and docs' result tables are generated, never edited by hand: every
``<!-- generated: ... -->`` block equals what ``benchmarks/docs_tables.py`` makes of its source, and
every source is a results file that its benchmark wrote beside its JSON rows."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("docs_tables", ROOT / "benchmarks" / "docs_tables.py")
docs_tables = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(docs_tables)


def _blocks():
    return [(page, m) for page in docs_tables.pages() for m in docs_tables.BLOCK.finditer(page.read_text())]


def test_every_generated_block_is_current():
    assert docs_tables.stale() == [], "run `python benchmarks/docs_tables.py` after a benchmark"


def test_generated_blocks_come_from_results_with_their_json():
    blocks = _blocks()
    assert len(blocks) >= 5 and any(page.name == "README.md" for page, _ in blocks)
    for page, m in blocks:
        src = ROOT / m["src"]
        assert src.is_relative_to(ROOT / "benchmarks" / "results") and src.suffix == ".md", (page.name, m["src"])
        assert src.with_suffix(".json").is_file(), f"{m['src']} has no JSON rows beside it"


def test_a_hand_edit_of_a_block_is_caught():
    page, m = _blocks()[0]
    text = page.read_text()
    edited = text[: m.start("body")] + m["body"].replace("|", "| 1", 1) + text[m.end("body"):]
    assert docs_tables.render(edited) == text  # regenerating restores the source's table


def test_the_nth_table_and_its_caption():
    src = "benchmarks/results/global_summary.md"
    whole = docs_tables.source_text(src, None)
    first = docs_tables.source_text(src, 1)
    assert first.startswith("| scene |") and first in whole
    assert "1,000 random free pairs" in first.split("\n\n", 1)[1]  # the caption travels with its table
