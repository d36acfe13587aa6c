"""A unit cannot take the run down silently (railcosim.common.supervise): a user's air spring that ends the process, aborts,
crashes, hangs in fmi2DoStep or sleeps in fmi2Instantiate ends `railcosim simulate` with exit code 1 and a message
naming the unit, the call and the time; the unpacked units and the partial result are removed; SIGTERM too."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from foreign import foreign_fmu
from test_swap import PARAMETERS, PORTS, swapping_scenario

SHORT = ["--set", "simulation.duration_s=7.0", "--set", "simulation.settle_s=2.0"]
UNIT = r"unit '[^']+' \({}\.fmu\)"


def misbehaving(tmp: Path, name: str, **defines: str) -> Path:
    """The car's scenario with its air springs swapped for the linear one, misbehaving as *defines* say."""
    fmu = foreign_fmu(tmp, name, "linear_air_spring.c", PORTS, PARAMETERS,
                      defines=[f"-D{k}={v}" for k, v in defines.items()])
    return swapping_scenario(tmp, fmu)


def simulate(tmp: Path, scenario: Path, *extra: str, timeout: float = 300) -> tuple[subprocess.CompletedProcess, Path]:
    private = tmp / "tmpdir"
    private.mkdir(exist_ok=True)
    env = {**os.environ, "TMPDIR": str(private)}
    env.pop("RAILCOSIM_SUPERVISE", None)
    done = subprocess.run([sys.executable, "-m", "railcosim.cli", *extra, "simulate", str(scenario),
                           "--out", str(tmp / "out"), "--quiet", *SHORT],
                          capture_output=True, text=True, timeout=timeout, env=env)
    return done, private


def assert_nothing_left(tmp: Path, private: Path) -> None:
    assert list(private.iterdir()) == [], "unpacked units left behind"
    assert not (tmp / "out").exists() and not (tmp / "out.partial").exists() and not (tmp / ".out.lock").exists()


@pytest.mark.parametrize("statement, what", [
    ("exit(0)", "the process ended with exit code 0 before the run finished"),
    ("abort()", "the run crashed with SIGABRT"),
    ("(*(volatile int *)0 = 1)", "the run crashed with SIGSEGV"),
])
def test_a_unit_that_ends_the_process_is_named(tmp_path, statement, what):
    name = {"exit(0)": "ExitingSpring", "abort()": "AbortingSpring"}.get(statement, "CrashingSpring")
    done, private = simulate(tmp_path, misbehaving(tmp_path, name, MISBEHAVE_IN_STEP=statement))
    assert done.returncode == 1, done.stderr
    assert what in done.stderr and "Traceback" not in done.stderr
    import re

    assert re.search(UNIT.format(name) + r", in fmi2DoStep at t = 1 s", done.stderr), done.stderr
    assert_nothing_left(tmp_path, private)


def test_a_unit_that_hangs_in_a_step_is_stopped_at_the_bound(tmp_path):
    scenario = misbehaving(tmp_path, "HangingSpring", MISBEHAVE_IN_STEP="for (;;) {}")
    started = time.monotonic()
    done, private = simulate(tmp_path, scenario, "--call-timeout", "3")
    assert done.returncode == 1 and time.monotonic() - started < 120
    assert "(HangingSpring.fmu), in fmi2DoStep at t = 1 s: no return within 3 s" in done.stderr, done.stderr
    assert_nothing_left(tmp_path, private)


def test_a_unit_that_sleeps_in_instantiate_is_stopped_at_the_bound(tmp_path):
    scenario = misbehaving(tmp_path, "SleepingSpring", MISBEHAVE_IN_INSTANTIATE="sleep(1000)")
    done, private = simulate(tmp_path, scenario, "--call-timeout", "3")
    assert done.returncode == 1
    assert "(SleepingSpring.fmu), in fmi2Instantiate" in done.stderr and "no return within 3 s" in done.stderr
    assert_nothing_left(tmp_path, private)


def test_sigterm_ends_the_run_and_removes_what_it_unpacked(tmp_path):
    private = tmp_path / "tmpdir"
    private.mkdir()
    env = {**os.environ, "TMPDIR": str(private)}
    env.pop("RAILCOSIM_SUPERVISE", None)
    from railcosim.common.paths import scenarios_dir

    proc = subprocess.Popen([sys.executable, "-m", "railcosim.cli", "simulate",
                             str(scenarios_dir() / "straight-80kmh.toml"), "--out", str(tmp_path / "out"), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 60
    while not any(private.rglob("*.so")) and time.monotonic() < deadline:  # the units are unpacked: the run is on
        time.sleep(0.05)
    assert any(private.rglob("*.so"))
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 128 + signal.SIGTERM
    assert list(private.iterdir()) == []
    assert not (tmp_path / "out.partial").exists() and not (tmp_path / ".out.lock").exists()
