"""Probe: ``plan_many``'s cost against the step of the fast fail's early verdict.

    python benchmarks/probes/verdict_after.py [scenes ...] [--after 0 32 64] [--queries 1000] [--rounds 3] [--workers 2]

``plan_many_setting.py`` for ``PlannerConfig.verdict_after`` (0: the verdict only in the replanning):
an early verdict stops the descents that would fail anyway and costs a verdict for every query still
descending at that step, those that then succeed included. Output: ``benchmarks/results/verdict_after.md``
and ``.json``.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from plan_many_setting import parser_for, probe  # noqa: E402


def main() -> int:
    args = parser_for("verdict_after", [0, 32, 64], "--after").parse_args()
    return probe("verdict_after", args, "python benchmarks/probes/verdict_after.py")


if __name__ == "__main__":
    raise SystemExit(main())
