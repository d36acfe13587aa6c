"""Every unit runs alone with its default inputs in fmpy and in an importer that shares no code with fmpy (JavaFMI,
org.siani.javafmi:fmu-wrapper from Maven Central, on the machine's Java), with the same results.

Tolerance: 1e-9 of each output's range (plus 1e-12 absolute). The same binary under the same calls gives the same
doubles but for the communication points, which the two importers add up differently (a unit in the last place;
measured: 7e-11 N on forces of 1e5 N); Java prints each value as its shortest exact decimal."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from railcosim.fmi.build import ensure_unit

RUNNER = Path(__file__).parent / "importers" / "javafmi"
STOP, STEP = 1.0, 1e-3
# JavaFMI 2.24 reaches into java.util.prefs when it unpacks an FMU; Java 17 allows it only when asked
JAVA_FLAGS = ["--add-opens", "java.prefs/java.util.prefs=ALL-UNNAMED"]


@pytest.fixture(scope="module")
def javafmi() -> list[str]:
    missing = [tool for tool in ("java", "mvn") if shutil.which(tool) is None]
    if missing:
        pytest.skip(f"JavaFMI needs {' and '.join(missing)} (OpenJDK 17 and Maven; .ci/run has them)")
    classpath = RUNNER / "target" / "classpath.txt"
    if not classpath.is_file() or not (RUNNER / "target" / "classes" / "RunUnit.class").is_file():
        subprocess.run(["mvn", "-q", "-B", "package", "dependency:build-classpath",
                        f"-Dmdep.outputFile={classpath}"], cwd=RUNNER, check=True)
    return ["java", *JAVA_FLAGS, "-cp", f"{RUNNER / 'target' / 'classes'}:{classpath.read_text().strip()}",
            "RunUnit"]


@pytest.mark.parametrize("unit", ["AirSpring", "Bogie", "Carbody", "Track", "TrackContact"])
def test_a_unit_gives_the_same_results_in_fmpy_and_in_javafmi(unit, javafmi, tmp_path):
    from fmpy import simulate_fmu

    fmu = ensure_unit(unit)
    out = subprocess.run([*javafmi, str(fmu), repr(STOP), repr(STEP)], capture_output=True, text=True, check=True)
    csv = tmp_path / "javafmi.csv"
    csv.write_text(out.stdout)
    java = np.genfromtxt(csv, delimiter=",", names=True, deletechars="")
    names = [n for n in java.dtype.names if n != "time"]
    ours = simulate_fmu(str(fmu), stop_time=STOP, step_size=STEP, output_interval=STEP, output=names)
    assert len(ours) == len(java) == round(STOP / STEP) + 1
    np.testing.assert_allclose(ours["time"], java["time"], rtol=0, atol=1e-12)
    moved = 0
    for name in names:
        a, b = np.asarray(ours[name], dtype=float), np.asarray(java[name], dtype=float)
        scale = max(np.ptp(a), np.abs(a).max(), 1.0)
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-9 * scale + 1e-12, err_msg=f"{unit}.{name}")
        moved += np.ptp(a) > 0
    if unit != "AirSpring":  # at its default inputs the air spring rests; the others move off their start
        assert moved > 0
