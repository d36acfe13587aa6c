"""Where the project's files are: the units' sources and data it reads, and the build folder it writes.

The files it reads (``modelDescription/``, ``fmus/``, ``scenarios/``, ``data/``) are those of the clone when the
package runs from one (an editable install, or ``src/`` on the path), else the copy that a wheel ships inside the
package, ``railcosim/share/``. What it builds (units, the object cache, the master's C kernel, contact tables) goes to
a user cache folder, never into either.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

__all__ = ["project_root", "model_description_dir", "fmus_dir", "scenarios_dir", "build_dir", "SHARED"]

PACKAGE = Path(__file__).resolve().parents[1]
SHARED = ("modelDescription", "fmus", "scenarios", "data")
"""The folders of the clone that a wheel ships under ``railcosim/share/`` (setup.py copies them)."""


def project_root() -> Path:
    """The folder that holds ``modelDescription/``, ``fmus/``, ``scenarios/`` and ``data/``: ``RAILCOSIM_ROOT`` if
    set, else the clone the package runs from, else the package's own ``share/``."""
    env = os.environ.get("RAILCOSIM_ROOT")
    candidates = [Path(env).resolve()] if env else [PACKAGE.parents[1], PACKAGE / "share"]
    for root in candidates:
        if (root / "modelDescription").is_dir() and (root / "fmus").is_dir():
            return root
    raise FileNotFoundError(
        f"{candidates[0]} holds no modelDescription/ and fmus/ folders"
        + ("" if env else f", nor does {candidates[1]}") + ": railcosim builds its units from them. Install it from "
        "a wheel or a clone ('pip install .' or 'pip install -e .'), or set RAILCOSIM_ROOT to a clone")


def model_description_dir() -> Path:
    return project_root() / "modelDescription"


def fmus_dir() -> Path:
    return project_root() / "fmus"


def scenarios_dir() -> Path:
    return project_root() / "scenarios"


def build_dir() -> Path:
    """Where built units and caches go: ``RAILCOSIM_BUILD`` if set (``--build-dir`` sets it), else a folder of the
    user's cache (platformdirs), one per source folder, so that two clones or installs never share a build."""
    env = os.environ.get("RAILCOSIM_BUILD")
    if env:
        return Path(env).resolve()
    import platformdirs

    key = hashlib.sha256(str(project_root()).encode()).hexdigest()[:12]
    return Path(platformdirs.user_cache_dir("railcosim")) / key
