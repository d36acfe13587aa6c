"""railcosim installs like any package: a wheel, installed into a fresh virtual environment, runs the flagship from a
folder outside the clone, builds its units into the user's cache and writes nothing into the installed package.

The venv sees the test environment's site-packages (``--system-site-packages``) for numpy, scipy, fmpy and the
others, so that the test needs no download of them; railcosim itself comes from the wheel alone (``--no-deps
--no-index``), and the test checks that it is the wheel's copy that runs. The wheel is built with build isolation,
as pip builds any package: that fetches setuptools from the package index once (pip caches it).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from railcosim.common.paths import project_root

pytestmark = pytest.mark.xdist_group("install")


def _clean_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("RAILCOSIM_ROOT", "RAILCOSIM_BUILD", "PYTHONPATH", "VIRTUAL_ENV")}
    return {**env, **extra}


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> Path:
    """A venv with railcosim installed from a wheel built from the clone's tracked files."""
    tmp = tmp_path_factory.mktemp("install")
    source = tmp / "source"
    files = subprocess.run(["git", "-C", str(project_root()), "ls-files", "-z", "--cached", "--others",
                            "--exclude-standard"], capture_output=True,
                           check=True).stdout.decode().split("\0")
    for name in filter(None, files):
        if (project_root() / name).is_file():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(project_root() / name, source / name)
    dist = tmp / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(dist), str(source)],
                   check=True, env=_clean_env(), timeout=600)
    wheel, = dist.glob("railcosim-*.whl")
    env_dir = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(env_dir)], check=True, timeout=300)
    subprocess.run([str(env_dir / "bin" / "python"), "-m", "pip", "install", "-q", "--no-deps", "--no-index",
                    str(wheel)], check=True, env=_clean_env(), timeout=300)
    return env_dir


def test_the_wheel_runs_the_flagship_from_a_folder_outside_the_clone(venv, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = _clean_env(XDG_CACHE_HOME=str(tmp_path / "cache"))
    where = subprocess.run([str(venv / "bin" / "python"), "-c",
                            "import railcosim, railcosim.common.paths as p; print(railcosim.__file__); "
                            "print(p.project_root()); print(p.build_dir())"],
                           cwd=elsewhere, env=env, capture_output=True, text=True, check=True).stdout.split()
    package = Path(where[0]).parent
    assert package.is_relative_to(venv), f"railcosim ran from {package}, not from the wheel in {venv}"
    assert Path(where[1]) == package / "share"
    assert Path(where[2]).is_relative_to(tmp_path / "cache" / "railcosim")
    installed = sorted(p for p in package.rglob("*") if "__pycache__" not in p.parts)

    run = subprocess.run([str(venv / "bin" / "railcosim"), "simulate", "straight-80kmh", "--out", "flagship"],
                         cwd=elsewhere, env=env, capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr[-3000:]
    summary = json.loads((elsewhere / "flagship" / "summary.json").read_text())
    from railcosim.scenario.files import load_scenario
    from railcosim.vehicle.simulate import run_scenario

    here = run_scenario(load_scenario(project_root() / "scenarios" / "straight-80kmh.toml"), tmp_path / "clone",
                        show_progress=False)
    assert summary["wz_vertical_mean"] == here["wz_vertical_mean"]  # the clone's car, to the last digit
    assert summary["wz_lateral_mean"] == here["wz_lateral_mean"]
    assert (Path(where[2]) / "fmus" / "TrackContact.fmu").is_file()  # built into the cache
    assert sorted(p for p in package.rglob("*") if "__pycache__" not in p.parts) == installed  # nothing written


def test_the_wheel_names_its_scenarios_when_one_is_not_found(venv, tmp_path):
    run = subprocess.run([str(venv / "bin" / "railcosim"), "simulate", "no-such-scenario", "--out", "x"],
                         cwd=tmp_path, env=_clean_env(XDG_CACHE_HOME=str(tmp_path / "cache")), capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 2
    assert "no-such-scenario: scenario file not found" in run.stderr and "straight-80kmh" in run.stderr
