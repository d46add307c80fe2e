"""Where a result came from: the machine and the git commit, recorded in every manifest and report."""

from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path

__all__ = ["machine_info", "git_commit"]


def machine_info() -> dict:
    """Platform, processor, cores and the versions of torch, Drake and Python."""
    import pydrake
    import torch

    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "torch": torch.__version__,
        "drake": getattr(pydrake, "__version__", "unknown"),
        "python": platform.python_version(),
    }


def git_commit() -> str:
    """The checkout's short commit, ``-dirty`` when tracked files changed ("unknown" outside git)."""
    try:
        here = Path(__file__).resolve().parent
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=here,
                             timeout=5)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, cwd=here, timeout=5).stdout.strip()
        return out.stdout.strip() + ("-dirty" if dirty else "") if out.returncode == 0 else "unknown"
    except Exception:  # pragma: no cover
        return "unknown"
