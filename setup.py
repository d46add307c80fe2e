"""Build hook: a wheel (``pip install .``) carries the shipped scenes and models.

The repository keeps the built-in scene files (``systems/``) and the shipped models, robots and
environments (``models/``) beside the package; an editable install reads them there. A regular
build copies both into the package as ``pc_drake/_shipped/`` (``pc_drake.paths.SHIPPED_ROOT``).
Everything else is declared in ``pyproject.toml``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

SHIPPED = ("systems", "models")
SKIP = shutil.ignore_patterns("__pycache__", "*.pyc")


class BuildPyWithShippedData(build_py):
    """``build_py`` that also copies ``systems/`` and ``models/`` into ``pc_drake/_shipped/``."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads the repository's folders
        root = Path(__file__).resolve().parent
        target = Path(self.build_lib) / "pc_drake" / "_shipped"
        for name in SHIPPED:
            shutil.rmtree(target / name, ignore_errors=True)
            shutil.copytree(root / name, target / name, ignore=SKIP)


setup(cmdclass={"build_py": BuildPyWithShippedData})
