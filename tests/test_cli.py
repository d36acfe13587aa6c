"""Every command answers --help."""

import subprocess

import pytest


@pytest.mark.parametrize("command", [[], ["build"], ["rig"], ["calibrate"], ["validate"], ["describe"], ["simulate"],
                                     ["optimize"], ["compare-sets"], ["export-ssp"]])
def test_help(command):
    proc = subprocess.run(["railcosim", *command, "--help"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "usage:" in proc.stdout


def test_units_doc_is_current():
    from railcosim.common.paths import project_root
    from railcosim.fmi.unitdoc import units_markdown

    assert (project_root() / "docs" / "units.md").read_text() == units_markdown(), \
        "docs/units.md is stale: run railcosim describe > docs/units.md"


def _rate_port(port: str) -> str | None:
    """The velocity port that goes with a position port of the units, or None for a port that is no position."""
    import re

    if re.fullmatch(r"r_rel\[\d\]", port):
        return port.replace("r_rel", "v_rel")
    if re.fullmatch(r".+\.r\[\d\]", port):
        return port.replace(".r[", ".v[")
    if port.startswith("track.") and not port.endswith("Rate"):
        return port + "Rate"
    return None


@pytest.mark.parametrize("unit", ["AirSpring", "Bogie", "Carbody", "Track", "TrackContact"])
def test_the_units_doc_examples_move_each_position_with_its_velocity(unit):
    import numpy as np

    from railcosim.fmi.unitdoc import EXAMPLES

    inputs = EXAMPLES[unit][0]
    t = np.linspace(0.0, 1.0, 100001)
    for port, expression in inputs.items():
        rate = _rate_port(port)
        if rate is None:
            continue
        assert rate in inputs, f"{unit}: {port} is moved without {rate}"
        x, v = (eval(e, {"np": np, "t": t}) for e in (expression, inputs[rate]))
        np.testing.assert_allclose(v, np.gradient(x, t), atol=1e-6 * np.ptp(v))


@pytest.mark.parametrize("unit", ["AirSpring", "Bogie", "Carbody", "Track", "TrackContact"])
def test_the_units_doc_examples_run_as_printed(unit, capsys):
    import re

    import numpy as np

    from railcosim.fmi.build import ensure_unit
    from railcosim.common.paths import project_root

    text = (project_root() / "docs" / "units.md").read_text()
    section = text.split(f"## {unit}\n", 1)[1].split("\n## ", 1)[0]
    (code,) = re.findall(r"```python\n(.*?)```", section, re.S)
    fmu = ensure_unit(unit)  # the test build's unit stands for the one 'railcosim build --out .' writes
    exec(code.replace(f'"{unit}.fmu"', repr(str(fmu))), {})
    low, high = map(float, capsys.readouterr().out.split()[-2:])
    assert np.isfinite([low, high]).all() and high > low  # the output follows the moved input


def test_python_dash_m_railcosim_is_the_command():
    import subprocess
    import sys

    from railcosim import __version__

    done = subprocess.run([sys.executable, "-m", "railcosim", "--version"], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and __version__ in done.stdout + done.stderr


def test_a_scheduler_without_dask_says_what_to_install(monkeypatch, tmp_path):
    import sys

    from railcosim.optimization.evaluation import Evaluator
    from railcosim.common.paths import scenarios_dir

    monkeypatch.setitem(sys.modules, "distributed", None)  # as if it were not installed
    evaluator = Evaluator(scenarios_dir() / "straight-80kmh.toml", [], None, 1, "tcp://127.0.0.1:1")
    with pytest.raises(RuntimeError, match=r"pip install 'railcosim\[dask\]'"):
        evaluator._map(["0" * 21])
