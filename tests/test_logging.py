"""Messages through ``logging`` (railcosim.common.log): the command prints them as it always has, -q and a command's
--quiet hide the notes but not the warnings or errors, -v shows the detail; as a library the package logs to the
``railcosim`` logger and prints nothing, and importing it configures no logging."""

from __future__ import annotations

import json
import logging
import re
import subprocess
import sys
from pathlib import Path

import pytest

from railcosim.cli import main
from railcosim.common.log import CommandFormatter
from railcosim.common.paths import scenarios_dir
from railcosim.common.results import MARKER, ResultFolder

FLAGSHIP = scenarios_dir() / "straight-80kmh.toml"
SHORT = ["simulation.duration_s=1.0", "simulation.settle_s=0.5", "simulation.comfort_window_s=0.5",
         "simulation.ramp_s=1.0"]
# eccentric wheels (tests/test_safety.py): the wheels leave the rail, and the run warns of it
LIFTOFF = ['track_contact."outOfRound.amplitude"=0.003', 'track_contact."outOfRound.order"=8',
           'track_contact."friction.mu0"=0.4']
RIG = ["rig", str(scenarios_dir() / "airspring-normal.toml"), "--set", "rig.frequencies_hz=[1.0]"]


def _sets(overrides: list[str]) -> list[str]:
    return [a for o in overrides for a in ("--set", o)]


def _interrupted(out: Path) -> str:
    """Leave what a run into *out* killed while writing leaves; the note the next run gives about it."""
    partial = out.with_name(out.name + ".partial")
    partial.mkdir(parents=True)
    (partial / MARKER).write_text('{"railcosim": "0.1.0", "complete": false, "entries": []}')
    return f"railcosim: the last run into {out} was interrupted before it finished"


def _lines(err: str) -> list[str]:
    """stderr's lines, a progress bar's carriage returns taken as line ends."""
    return [line for line in re.split(r"[\r\n]", err) if line.strip()]


def test_the_format_is_the_commands_of_old():
    def text(level: int, command: str | None = None) -> str:
        record = logging.LogRecord("railcosim.x", level, __file__, 1, "it %s", ("happened",), None)
        if command:
            record.command = command
        return CommandFormatter().format(record)

    assert text(logging.INFO) == "railcosim: it happened"
    assert text(logging.WARNING) == "railcosim: warning: it happened"
    assert text(logging.DEBUG) == "railcosim: debug: it happened"
    assert text(logging.ERROR, "rig") == "railcosim rig: error: it happened"
    assert text(logging.INFO, "simulate") == "railcosim simulate: it happened"


def _console(*argv: str) -> subprocess.CompletedProcess:
    """The console command as a user runs it: supervised, its work in a forked child."""
    return subprocess.run([sys.executable, "-m", "railcosim", *argv], capture_output=True, text=True, timeout=600)


def test_a_commands_note_and_warnings_reach_stderr_once_each_as_before(tmp_path):
    out = tmp_path / "run"
    note = _interrupted(out)
    done = _console("simulate", str(FLAGSHIP), "--out", str(out), *_sets(SHORT + LIFTOFF))
    assert done.returncode == 0, done.stderr
    warnings = json.loads((out / "summary.json").read_text())["safety"]["warnings"]
    assert warnings, "the eccentric wheels no longer lift off: this test needs another warning"
    ours = [line for line in _lines(done.stderr) if line.startswith("railcosim")]
    # the child prints them, the parent does not repeat them: each line once, in the old words
    assert ours == [line for line in ours if line.startswith(note)] + [f"railcosim: warning: {w}" for w in warnings]
    assert len([line for line in ours if line.startswith(note)]) == 1
    assert "wrote " in done.stdout and "Sperling Wz" in done.stdout  # results stay on stdout


def test_quiet_hides_the_note_and_the_progress_bar_but_keeps_the_warnings(tmp_path):
    out = tmp_path / "run"
    note = _interrupted(out)
    done = _console("-q", "simulate", str(FLAGSHIP), "--out", str(out), *_sets(SHORT + LIFTOFF))
    assert done.returncode == 0, done.stderr
    warnings = json.loads((out / "summary.json").read_text())["safety"]["warnings"]
    assert done.stderr.splitlines() == [f"railcosim: warning: {w}" for w in warnings]
    assert note not in done.stderr and "simulate:" not in done.stderr  # no note, no bar
    assert not out.with_name("run.partial").exists()  # cleaned up all the same


@pytest.mark.parametrize("quiet", [None, "-q", "--quiet", "--quiet after the command"])
def test_a_commands_own_quiet_hides_notes_as_minus_q_does(tmp_path, capsys, quiet):
    out = tmp_path / "rig"
    note = _interrupted(out)
    before = [quiet] if quiet in ("-q", "--quiet") else []
    after = ["--quiet"] if quiet == "--quiet after the command" else []
    assert main([*before, *RIG, "--out", str(out), *after]) == 0
    err = capsys.readouterr().err
    if quiet is None:
        assert err.count(note) == 1 and "rig:" in err  # the note, and the progress bar
    else:
        assert err == ""  # no note, no progress bar: the global -q reaches the command's --quiet too


def test_verbose_shows_the_detail(tmp_path, capsys):
    assert main(RIG + ["--quiet", "--out", str(tmp_path / "a")]) == 0
    assert "debug:" not in capsys.readouterr().err
    assert main(["-v", *RIG, "--quiet", "--out", str(tmp_path / "b")]) == 0
    assert "railcosim: debug: unit AirSpring: " in capsys.readouterr().err  # which unit the rig drove


def test_an_error_keeps_its_words_under_quiet(tmp_path, capsys):
    target = tmp_path / "result.txt"
    target.write_text("keep me")
    assert main(["-q", *RIG, "--out", str(target)]) == 2
    assert capsys.readouterr().err == (f"railcosim rig: error: {target}: is a file, not a folder; nothing was "
                                       "written. Give a folder with --out\n")
    assert main(["-q", "validate", str(tmp_path / "none.fmu")]) == 2  # validate takes the global flags too
    assert capsys.readouterr().err == f"railcosim validate: error: {tmp_path / 'none.fmu'}: no such file\n"


def test_a_command_called_from_python_leaves_the_logger_as_it_was(tmp_path, capsys, caplog):
    """A program with logging of its own (here pytest's handler on the root logger) that calls the command: the
    command's messages are printed once, not passed on to the program's handlers as well; afterwards the package
    logs to the program's handlers again."""
    logger = logging.getLogger("railcosim")
    out = tmp_path / "rig"
    note = _interrupted(out)
    with caplog.at_level(logging.DEBUG, logger="railcosim"):
        assert main([*RIG, "--out", str(out)]) == 0
        assert capsys.readouterr().err.count(note) == 1
        assert [r for r in caplog.records if r.name.startswith("railcosim")] == []
        assert logger.propagate and all(isinstance(h, logging.NullHandler) for h in logger.handlers)
        logging.getLogger("railcosim.test").info("after the command")
    assert [r.getMessage() for r in caplog.records] == ["after the command"]
    assert capsys.readouterr().err == ""


def test_as_a_library_a_note_goes_to_the_railcosim_logger_and_is_not_printed(tmp_path, capsys, caplog):
    out = tmp_path / "result"
    _interrupted(out)
    with caplog.at_level(logging.INFO, logger="railcosim"):
        with ResultFolder(out) as folder:
            (folder / "a.txt").write_text("a")
    (record,) = caplog.records
    assert record.name == "railcosim.common.results" and record.levelno == logging.INFO
    assert record.getMessage().startswith(f"the last run into {out} was interrupted before it finished")
    assert capsys.readouterr().err == ""


def test_as_a_library_a_runs_warnings_go_to_the_railcosim_logger(tmp_path, capsys, caplog):
    from railcosim.scenario.files import load_scenario
    from railcosim.vehicle.simulate import run_scenario

    with caplog.at_level(logging.WARNING, logger="railcosim"):
        summary = run_scenario(load_scenario(FLAGSHIP, SHORT + LIFTOFF), tmp_path / "run", show_progress=False)
    warned = [r for r in caplog.records if r.levelno == logging.WARNING and r.name.startswith("railcosim.")]
    assert [r.getMessage() for r in warned] == summary["safety"]["warnings"] != []
    assert "warning" not in capsys.readouterr().err  # the caller's logging decides; the package prints nothing


def test_no_c_compiler_is_said_once_as_a_warning(tmp_path, monkeypatch, caplog):
    from railcosim.cosim import kernel

    monkeypatch.setattr(kernel.Kernel, "_loaded", None)
    monkeypatch.setattr(kernel.Kernel, "_unavailable", False)
    monkeypatch.setattr(kernel, "build_dir", lambda: tmp_path)  # no kernel compiled there yet
    monkeypatch.setattr(kernel.shutil, "which", lambda name: None)
    with caplog.at_level(logging.WARNING, logger="railcosim"):
        assert kernel.Kernel.load() is None and kernel.Kernel.load() is None
    assert [(r.name, r.getMessage()) for r in caplog.records] == [
        ("railcosim.cosim.kernel", "no C compiler: the master runs its Python loop (slower)")]


def test_importing_the_package_configures_no_logging():
    code = """
import logging, sys
import railcosim, railcosim.cli, railcosim.vehicle.simulate, railcosim.measure.diagnose, railcosim.optimization.ga
root, ours = logging.getLogger(), logging.getLogger("railcosim")
assert root.handlers == [] and root.level == logging.WARNING, (root.handlers, root.level)
assert [type(h) for h in ours.handlers] == [logging.NullHandler] and ours.level == logging.NOTSET and ours.propagate
logging.getLogger("railcosim.vehicle.simulate").warning("a warning nobody configured")  # NullHandler: silent
print("ok")
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout == "ok\n" and done.stderr == "", done.stderr
