"""Fill the generated tables of the README and docs/ from the results the benchmarks wrote.

A block

    <!-- generated: benchmarks/results/global_summary.md -->
    ...
    <!-- /generated -->

receives that file (which the benchmark script wrote together with its ``.json`` rows); with
``#N`` after the path (``budget_se2_house_piano.md#1``) only its N-th table (a run of ``|`` lines),
with the caption lines right after it. Nothing between the markers is written by hand:
``tests/test_docs_tables.py`` fails when a block differs from its source.

    python benchmarks/docs_tables.py            # rewrite the blocks
    python benchmarks/docs_tables.py --check    # exit 1 and name the stale blocks
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"(<!-- generated: (?P<src>[^\s#]+)(?:#(?P<n>\d+))? -->\n)(?P<body>.*?)(<!-- /generated -->)", re.S)


def pages() -> list[Path]:
    """The README and every page of docs/."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def source_text(src: str, n: int | None) -> str:
    """The whole generated file, or its ``n``-th table (1-based) with the paragraph right after it
    when that is a caption (not another table or a heading)."""
    path = ROOT / src
    if not path.is_file():
        raise SystemExit(f"{src}: no such results file")
    text = path.read_text().strip()
    if n is None:
        return text
    paras = [p.strip("\n") for p in re.split(r"\n\s*\n", text) if p.strip()]
    tables = [i for i, p in enumerate(paras) if p.lstrip().startswith("|")]
    if not 1 <= n <= len(tables):
        raise SystemExit(f"{src}#{n}: the file has {len(tables)} tables")
    i = tables[n - 1]
    caption = paras[i + 1] if i + 1 < len(paras) and not paras[i + 1].lstrip().startswith(("|", "#")) else None
    return paras[i] + (f"\n\n{caption}" if caption else "")


def render(text: str) -> str:
    """``text`` with every generated block refilled from its source."""
    return BLOCK.sub(lambda m: m.group(1) + source_text(m["src"], int(m["n"]) if m["n"] else None) + "\n" + m.group(5),
                     text)


def stale() -> list[str]:
    """``page: source`` of every block that differs from its source."""
    out = []
    for page in pages():
        text = page.read_text()
        for m in BLOCK.finditer(text):
            want = source_text(m["src"], int(m["n"]) if m["n"] else None) + "\n"
            if m["body"] != want:
                out.append(f"{page.relative_to(ROOT)}: {m['src']}" + (f"#{m['n']}" if m["n"] else ""))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true", help="only report stale blocks (exit status 1)")
    args = parser.parse_args()
    if args.check:
        bad = stale()
        for line in bad:
            print(f"stale: {line}")
        sys.exit(1 if bad else 0)
    for page in pages():
        text = page.read_text()
        new = render(text)
        if new != text:
            page.write_text(new)
            print(f"updated {page.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
