"""Nothing lost: runs of `railcosim simulate` killed (SIGKILL) at random points leave in their folder either the
previous complete result or a complete new one, never a mixture; the next run says what it found."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from railcosim.common.paths import scenarios_dir
from railcosim.common.results import MARKER
from railcosim.vehicle.simulate import read_timeseries

SHORT = ["--set", "simulation.duration_s=7.0", "--set", "simulation.settle_s=2.0"]


def command(out: Path, volume_l: float) -> list[str]:
    # not --quiet: it hides the notes too (as railcosim -q), and the next run's note is what a test reads
    return [sys.executable, "-m", "railcosim.cli", "simulate", str(scenarios_dir() / "straight-80kmh.toml"),
            "--out", str(out), *SHORT, "--reservoir-volume", str(volume_l)]


def assert_complete(out: Path) -> dict:
    """The folder holds one run's complete result: exactly its files, and the time series is the summary's."""
    summary = json.loads((out / "summary.json").read_text())
    marker = json.loads((out / MARKER).read_text())  # ours, complete, listing what it wrote
    assert marker["complete"] and marker["entries"] == sorted(["summary.json", *summary["files"]])
    assert sorted(p.name for p in out.iterdir()) == sorted([MARKER, "summary.json", *summary["files"]])
    series, _ = read_timeseries(out / "timeseries.csv")
    a = series["carbody.sensor[1].a[3]"][series["time_s"] >= 2.0]
    assert np.sqrt(np.mean(a ** 2)) == pytest.approx(summary["comfort"]["carbody_front_z"]["rms_m_s2"], rel=1e-6)
    return summary


def test_runs_killed_at_random_points_leave_a_complete_result(tmp_path):
    out = tmp_path / "run"
    started = time.perf_counter()
    subprocess.run(command(out, 40.0), check=True, capture_output=True)
    full = time.perf_counter() - started
    assert_complete(out)
    rng = random.Random(7)
    for volume in (60.0, 80.0, 100.0, 120.0, 140.0):
        proc = subprocess.Popen(command(out, volume), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.3, 1.1) * full)
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        summary = assert_complete(out)  # the previous result, or this run's if it finished
        assert summary["air_spring"]["reservoirVolume"] in {v * 1e-3 for v in (40.0, 60.0, 80.0, 100.0, 120.0, 140.0)}
    subprocess.run(command(out, 40.0), check=True, capture_output=True)
    assert_complete(out)
    assert not out.with_name("run.partial").exists() and not out.with_name("run.previous").exists()


def test_the_next_run_says_what_an_interrupted_run_left(tmp_path):
    out = tmp_path / "run"
    subprocess.run(command(out, 40.0), check=True, capture_output=True)
    # what a run killed while writing leaves: its partial folder beside the complete previous result
    partial = out.with_name("run.partial")
    partial.mkdir()
    (partial / MARKER).write_text('{"railcosim": "0.1.0", "complete": false, "entries": []}')
    (partial / "timeseries.csv").write_text("time_s [s]\n0.0\n")
    done = subprocess.run(command(out, 60.0), check=True, capture_output=True, text=True)
    assert "was interrupted before it finished" in done.stderr and "previous complete result is kept" in done.stderr
    assert not partial.exists() and assert_complete(out)["air_spring"]["reservoirVolume"] == pytest.approx(0.06)
    # killed between the two renames of a commit: the previous complete result comes back
    os.replace(out, out.with_name("run.previous"))
    done = subprocess.run(command(out, 80.0), check=True, capture_output=True, text=True)
    assert "the previous complete result was restored" in done.stderr
    assert_complete(out)


def test_a_command_killed_while_writing_takes_its_work_with_it(tmp_path):
    """SIGKILL to the command (the supervising parent) while its child writes the result and draws the figures:
    the child and the drawing process end with it, so the folder's lock is free for the next run at once."""
    out = tmp_path / "run"
    lock = tmp_path / ".run.lock"
    proc = subprocess.Popen(command(out, 40.0), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120.0
    while not (lock.exists() and lock.read_text().strip()) and time.monotonic() < deadline:
        time.sleep(0.005)  # the lock is taken when the run starts to write its result
    assert proc.poll() is None, "the run ended before it wrote"
    writer = int(lock.read_text())
    assert writer != proc.pid  # the child writes
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        try:
            os.kill(writer, 0)
        except ProcessLookupError:
            break
        time.sleep(0.01)
    else:
        pytest.fail(f"the run's child {writer} outlived the killed command")
    done = subprocess.run(command(out, 60.0), capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert assert_complete(out)["air_spring"]["reservoirVolume"] == pytest.approx(0.06)


def lock_freed(path: Path, within_s: float) -> bool:
    """Whether the flock on *path* is free within *within_s*: all the processes that held it have ended."""
    from railcosim.common.supervise import lock_is_free

    deadline = time.monotonic() + within_s
    while not lock_is_free(path):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def test_the_next_run_removes_the_private_folder_of_a_killed_one_not_of_a_live_one(tmp_path):
    """A command killed with SIGKILL cannot remove its private temporary folder (its unpacked units, a few MB); the
    next run removes it, knowing it by its lock, which the OS freed. A folder whose run is on stays."""
    private = tmp_path / "tmpdir"
    private.mkdir()
    env = {**os.environ, "TMPDIR": str(private)}

    def runs() -> set[Path]:
        # the runs' private folders, not the file that tempfile makes and removes there to find it writable
        return set(private.glob("railcosim-run-*"))

    def started(out: Path, *extra: str) -> subprocess.Popen:
        """A run, once its units are unpacked in a private folder of its own."""
        before = runs()
        proc = subprocess.Popen([*command(out, 40.0), *extra], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, env=env)
        deadline = time.monotonic() + 120.0
        while not any(next(f.rglob("*.so"), None) for f in runs() - before) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert runs() - before, "the run made no private folder"
        return proc

    killed = started(tmp_path / "killed", "--set", "simulation.duration_s=600")
    folders = list(runs())
    assert len(folders) == 1 and next(folders[0].rglob("*.so"), None) is not None
    os.kill(killed.pid, signal.SIGKILL)
    killed.wait()
    assert lock_freed(folders[0] / ".held", within_s=60.0)  # its child ends with it (PR_SET_PDEATHSIG)
    assert folders[0].exists()  # what SIGKILL leaves
    live = started(tmp_path / "live", "--set", "simulation.duration_s=600")
    assert not folders[0].exists()  # removed by the next run
    live_folder, = runs()
    done = subprocess.run(command(tmp_path / "third", 40.0), capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    assert list(private.iterdir()) == [live_folder]  # the live run's folder kept, the third run's removed
    live.send_signal(signal.SIGTERM)
    assert live.wait(timeout=60) == 128 + signal.SIGTERM
    assert list(private.iterdir()) == []
