"""Shared fixtures: units are built once per test session into a temporary folder."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

import pytest

# units that commands build on demand go to a temporary folder, not into the repository's build/, removed when the
# process that made it ends (pytest-xdist's workers inherit the controller's, which ends last). One that the caller
# names in RAILCOSIM_BUILD is theirs and stays. (Made only where none is named: each worker made an empty one.)
if "RAILCOSIM_BUILD" not in os.environ:
    os.environ["RAILCOSIM_BUILD"] = tempfile.mkdtemp(prefix="railcosim-test-build-")
    atexit.register(shutil.rmtree, os.environ["RAILCOSIM_BUILD"], True)

from railcosim.fmi.build import build_unit


@pytest.fixture(scope="session")
def air_spring_fmu(tmp_path_factory):
    return build_unit("AirSpring", tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def carbody_fmu(tmp_path_factory):
    return build_unit("Carbody", tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def bogie_fmu(tmp_path_factory):
    return build_unit("Bogie", tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def contact_fmu(tmp_path_factory):
    return build_unit("TrackContact", tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def mechanics_lib(tmp_path_factory):
    """contact_mechanics.c compiled once per session (tests/mechanics.py)."""
    from mechanics import load

    return load(tmp_path_factory.mktemp("mechanics"))
