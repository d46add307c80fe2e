"""Copy generated result tables into the README between their markers.

``<!-- global_summary -->`` ... ``<!-- /global_summary -->`` receives
``benchmarks/results/global_summary.md``.

    python benchmarks/readme_tables.py
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TABLES = {"global_summary": ROOT / "benchmarks" / "results" / "global_summary.md"}


def main() -> None:
    readme = ROOT / "README.md"
    text = readme.read_text()
    for name, path in TABLES.items():
        body = path.read_text().strip()
        pattern = re.compile(rf"(<!-- {name} -->\n).*?(<!-- /{name} -->)", re.S)
        text = pattern.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)
    readme.write_text(text)


if __name__ == "__main__":
    main()
