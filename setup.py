"""Build hook: ship the repository's data folders inside the package.

``scenes/`` and ``materials/`` live at the repository root (where users and the docs find them); a
wheel or ``pip install .`` (not editable) copies them into ``pipescan/data/``, which
:mod:`pipescan.paths` searches after ``PIPESCAN_DATA`` and the source checkout. All other metadata
is in pyproject.toml.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
DATA_FOLDERS = ("scenes", "materials")


class BuildPyWithData(build_py):
    def run(self):
        super().run()
        dest = Path(self.build_lib) / "pipescan" / "data"
        for sub in DATA_FOLDERS:
            src = ROOT / sub
            if src.is_dir():
                shutil.copytree(src, dest / sub, dirs_exist_ok=True,
                                ignore=shutil.ignore_patterns("__pycache__", ".*"))


setup(cmdclass={"build_py": BuildPyWithData})
