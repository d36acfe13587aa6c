"""Units under abuse: random FMI 2.0 call sequences (tests/c/fuzz_unit.c) against every unit, under AddressSanitizer,
LeakSanitizer and UBSan: NaN, infinite, huge and tiny values, zero, negative and absurd steps, unknown value
references, corrupted FMU states, and calls in every phase of the state machine. Every call must return an
fmi2Status, every fmi2Error must come with a logged message, nothing may crash, leak, hang or trip a sanitizer.

A short run here; a longer one: ``RAILCOSIM_FUZZ_PROGRAMS=300000 python -m pytest tests/test_fuzz.py`` (docs/
hardening.md). A failing program can be replayed from its seed (the message gives it)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from test_sanitizers import SANITIZER_REPORTS, UNITS, _run, _tail, sanitized_driver

FUZZER = Path(__file__).parent / "c" / "fuzz_unit.c"
PROGRAMS = int(os.environ.get("RAILCOSIM_FUZZ_PROGRAMS", "1500"))
LENGTH = 2000  # bytes of a program: some hundred calls


@pytest.mark.parametrize("unit", UNITS)
def test_random_call_sequences_under_sanitizers(unit: str, tmp_path: Path) -> None:
    exe, env = sanitized_driver(unit, tmp_path, FUZZER)
    seed = 1 + UNITS.index(unit)
    run = _run([str(exe), str(seed), str(PROGRAMS), str(LENGTH)], tmp_path, env=env,
               timeout=max(120.0, PROGRAMS / 50))
    report = (f"replay: {exe} {seed} {PROGRAMS} {LENGTH}\nexit code {run.returncode}\n--- stdout\n{_tail(run.stdout)}"
              f"\n--- stderr\n{_tail(run.stderr, 80)}")
    found = [marker for marker in SANITIZER_REPORTS if marker in run.stderr]
    assert not found, f"{unit}: sanitizer reported {found}\n{report}"
    assert run.returncode == 0 and "fuzz_unit: OK" in run.stdout, f"{unit}: {report}"
    # the programs reached the physics, not only the state machine's refusals
    steps = int(re.search(r"(\d+) steps taken", run.stdout).group(1))
    assert steps > 10 * PROGRAMS, f"{unit}: only {steps} steps in {PROGRAMS} programs\n{report}"
