"""Fuzzed input through the command line (issue #13, item 5): Hypothesis mutates the flagship scenario, a measured
record and an FMU archive, and every outcome must be a clean result or one of the project's own errors: no traceback
(shown, or hidden by the CLI as "an error of railcosim itself"), no signal, no run past the bound, no process left
running, no file outside the output folder (the run's folder, its private TMPDIR and HOME are checked before and
after; the build folder may gain only its caches), and exit 0 only with the command's complete result.

The mutations, the runner and the classification are in ``tools/fuzz_inputs.py`` (its docstring lists what each
kind mutates). Each run is ``railcosim ...`` in a process of its own, forked from a server that has imported the
package once, in a fresh folder with a private TMPDIR, HOME and build folder.

- Short run, part of the suite (deterministic: ``derandomize``; about a minute):
  ``python -m pytest tests/test_input_fuzz.py``. ``RAILCOSIM_INPUT_FUZZ_EXAMPLES=N`` runs N examples per kind,
  ``RAILCOSIM_INPUT_FUZZ_SHRINK=1`` lets Hypothesis shrink a failing example (each step is a run: minutes),
  ``RAILCOSIM_INPUT_FUZZ_STRICT=1`` counts a library exception passed through as the message (``error: ValueError:
  ...``, not one of the project's own errors) as a failure too.
- Long run, 2000 mutations of each kind, with the counts (clean results, project errors, tracebacks, hangs, stray
  files, ...) and the distinct failures grouped by the code that raised, failing cases saved for replay:
  ``python tools/fuzz_inputs.py --kind scenario --count 2000`` (likewise ``record``, ``fmu``; ``--kind all``), and
  ``python tools/fuzz_inputs.py --replay DIR`` reruns one saved case with the real ``python -m railcosim.cli``.

A failure's message gives the mutation, the command, the traceback's last line or the symptom, where it was raised,
and the command that replays it.
"""

from __future__ import annotations

import atexit
import importlib.util
import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("fuzz_inputs", ROOT / "tools" / "fuzz_inputs.py")
fuzz = importlib.util.module_from_spec(_spec)
sys.modules["fuzz_inputs"] = fuzz
_spec.loader.exec_module(fuzz)

# Hypothesis keeps nothing in the repository (no example database; its other caches in a temporary folder)
try:
    from hypothesis.configuration import set_hypothesis_home_dir

    _HOME = tempfile.mkdtemp(prefix="railcosim-hypothesis-")
    set_hypothesis_home_dir(_HOME)
    atexit.register(shutil.rmtree, _HOME, True)
except ImportError:  # pragma: no cover
    pass

_N = os.environ.get("RAILCOSIM_INPUT_FUZZ_EXAMPLES")
EXAMPLES = {"scenario": int(_N or 30), "record": int(_N or 24), "fmu": int(_N or 20)}
TIMEOUT = 45.0  # s, the bound on one run here (a run of the cut-short flagship takes about 3 s)
PHASES = (Phase.explicit, Phase.generate) + ((Phase.shrink,) if os.environ.get("RAILCOSIM_INPUT_FUZZ_SHRINK") else ())
# one worker of the suite runs the whole module, so that its harness (clean inputs made once) is set up once
pytestmark = pytest.mark.xdist_group("input_fuzz")


def fuzz_settings(kind: str):
    return settings(max_examples=EXAMPLES[kind], derandomize=True, database=None, deadline=None, phases=PHASES,
                    suppress_health_check=list(HealthCheck), print_blob=False)


@pytest.fixture(scope="module")
def harness(tmp_path_factory):
    h = fuzz.Harness(tmp_path_factory.mktemp("input-fuzz"), jobs=min(2, os.cpu_count() or 1), log=lambda s: None,
                     strict=os.environ.get("RAILCOSIM_INPUT_FUZZ_STRICT") == "1")
    h.start()
    yield h
    h.close()


def assert_property(harness, case) -> None:
    """Every command of *case* ends in a clean result or one of the project's own errors."""
    outcomes = harness.run_case(case, locate=True)
    failed = [o for o in outcomes if o.failed]
    if not failed:
        harness.discard(outcomes)
    assert not failed, fuzz.explain(case, outcomes)


def test_unmutated_inputs_give_clean_results(harness):
    # the harness itself: the unmutated flagship, record and FMU run cleanly through every command, so that a
    # mutation's error is the mutation's
    for case in fuzz.unmutated_cases(harness.inputs, TIMEOUT):
        outcomes = harness.run_case(case)
        bad = [o for o in outcomes if o.category != "clean"]
        assert not bad, fuzz.explain(case, bad) + "\n" + "\n".join(o.report() for o in bad)
        harness.discard(outcomes)


def test_the_harness_sees_stray_files_and_hangs(harness):
    # the detectors themselves: a result written beside the output folder is stray, a run past its bound a hang
    case = fuzz.unmutated_cases(harness.inputs, TIMEOUT)[0]
    beside = fuzz.Command("simulate", ["simulate", fuzz.FLAGSHIP, "--out", "elsewhere", "--quiet"], "out", TIMEOUT)
    o = harness.run_command(case, beside)
    stray = [p for p in o.problems if p.category == "stray"]
    assert stray and "work/elsewhere/" in stray[0].detail, o.report()  # (and "incomplete": no result in out/)
    slow = fuzz.Command("simulate", ["simulate", fuzz.FLAGSHIP, "--out", "out", "--quiet"], "out", 0.3)
    o = harness.run_command(case, slow)
    assert o.problems and o.problems[0].category == "hang", o.report()
    harness.discard([o])


@fuzz_settings("scenario")
@given(data=st.data())
def test_mutated_flagship_scenario(harness, data):
    assert_property(harness, fuzz.scenario_case(fuzz.HypothesisChooser(data), harness.inputs, TIMEOUT))


@fuzz_settings("record")
@given(data=st.data())
def test_mutated_measurement_record(harness, data):
    assert_property(harness, fuzz.record_case(fuzz.HypothesisChooser(data), harness.inputs, TIMEOUT))


@fuzz_settings("fmu")
@given(data=st.data())
def test_mutated_fmu_archive(harness, data):
    assert_property(harness, fuzz.fmu_case(fuzz.HypothesisChooser(data), harness.inputs, TIMEOUT))


@pytest.mark.parametrize("name", sorted(fuzz.PINNED))
def test_pinned_mutation(harness, name):
    # one mutation of each failure class the long run found, pinned: a quick check of each fix
    assert_property(harness, fuzz.PINNED[name](harness.inputs, TIMEOUT))
