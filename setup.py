"""The wheel carries the units' sources and data: build_py copies the clone's modelDescription/, fmus/, scenarios/
and data/ into railcosim/share/ (railcosim.common.paths reads them there when no clone is at hand). Everything else
is in pyproject.toml."""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

SHARED = ("modelDescription", "fmus", "scenarios", "data")  # railcosim.common.paths.SHARED


class BuildWithUnitSources(build_py):
    def run(self):
        super().run()
        if self.editable_mode:  # an editable install reads the clone itself
            return
        here = Path(__file__).resolve().parent
        share = Path(self.build_lib) / "railcosim" / "share"
        for name in SHARED:
            shutil.copytree(here / name, share / name, dirs_exist_ok=True,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.o", "*.so"))


setup(cmdclass={"build_py": BuildWithUnitSources})
