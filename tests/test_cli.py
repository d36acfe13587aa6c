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
    from railcosim.paths import project_root
    from railcosim.unitdoc import units_markdown

    assert (project_root() / "docs" / "units.md").read_text() == units_markdown(), \
        "docs/units.md is stale: run railcosim describe > docs/units.md"


@pytest.mark.parametrize("unit", ["AirSpring", "Bogie", "Carbody", "TrackContact"])
def test_the_units_doc_examples_run_as_printed(unit, capsys):
    import re

    import numpy as np

    from railcosim.build import ensure_unit
    from railcosim.paths import project_root

    text = (project_root() / "docs" / "units.md").read_text()
    section = text.split(f"## {unit}\n", 1)[1].split("\n## ", 1)[0]
    (code,) = re.findall(r"```python\n(.*?)```", section, re.S)
    fmu = ensure_unit(unit)  # the test build's folder stands for build/fmus
    exec(code.replace(f"build/fmus/{unit}.fmu", str(fmu)), {})
    low, high = map(float, capsys.readouterr().out.split()[-2:])
    assert np.isfinite([low, high]).all() and high > low  # the output follows the moved input
