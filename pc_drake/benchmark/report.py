"""Writing a benchmark script's results: a Markdown table and the JSON rows behind it."""

from __future__ import annotations

import json
from pathlib import Path

from pc_drake.files import write_text_atomic
from pc_drake.provenance import machine_info

__all__ = ["write_report"]


def write_report(out, lines: list[str], rows: list[dict], *, quiet: bool = False) -> None:
    """``out.md`` (the ``lines``) and ``out.json`` (the machine and the ``rows``); prints the table
    unless ``quiet``."""

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    for suffix, text in ((".md", "\n".join(lines) + "\n"),
                         (".json", json.dumps({"machine": machine_info(), "rows": rows}, indent=1))):
        write_text_atomic(out.with_suffix(suffix), text)  # whole files only: a copy beside it may read them
    if not quiet:
        print("\n".join(lines))
