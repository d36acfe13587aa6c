"""Swapping a unit of the car for a user's FMU: a linear spring-damper air spring built here from a few lines of C
(tests/c/linear_air_spring.c, no railcosim code), checked against what the car needs, then run in the car."""

from __future__ import annotations

from pathlib import Path

import pytest

from foreign import foreign_fmu
from railcosim.fmi.interface import InterfaceError
from railcosim.common.paths import scenarios_dir
from railcosim.scenario.files import ScenarioError, load_scenario
from railcosim.vehicle.simulate import run_scenario

HERE = Path(__file__).parent
# name, value reference, causality, unit
PORTS = [*((f"r_rel[{i}]", i - 1, "input", "m") for i in (1, 2, 3)),
         *((f"v_rel[{i}]", i + 2, "input", "m/s") for i in (1, 2, 3)), ("rollAngle", 6, "input", "rad"),
         *((f"f[{i}]", i + 6, "output", "N") for i in (1, 2, 3)),
         ("kz", 10, "parameter", "N/m"), ("cz", 11, "parameter", "N.s/m"), ("kxy", 12, "parameter", "N/m"),
         ("cxy", 13, "parameter", "N.s/m"), ("staticForce", 14, "parameter", "N")]
PARAMETERS = {"kz": 4.1e5, "cz": 3.0e4, "kxy": 1.5e5, "cxy": 5.0e3, "staticForce": 81269.0}
SHORT = ["simulation.duration_s=7.0", "simulation.settle_s=2.0"]


def linear_air_spring(tmp: Path, ports=PORTS, name: str = "LinearAirSpring") -> Path:
    return foreign_fmu(tmp, name, "linear_air_spring.c", ports, PARAMETERS)


def swapping_scenario(tmp: Path, fmu: Path, parameters=PARAMETERS, unit: str = "AirSpring") -> Path:
    body = ", ".join(f"{k} = {v!r}" for k, v in parameters.items())
    path = tmp / "swapped.toml"
    path.write_text(f'extends = "{scenarios_dir() / "straight-80kmh.toml"}"\n\n'
                    f'[units.{unit}]\nfmu = "{fmu.name}"\nparameters = {{ {body} }}\n')
    return path


def test_the_car_runs_with_a_users_linear_air_spring(tmp_path):
    fmu = linear_air_spring(tmp_path)
    swapped = run_scenario(load_scenario(swapping_scenario(tmp_path, fmu), SHORT), tmp_path / "swapped",
                           show_progress=False, artifacts=False)
    ours = run_scenario(load_scenario(scenarios_dir() / "straight-80kmh.toml", SHORT), tmp_path / "ours",
                        show_progress=False, artifacts=False)
    # the four linear springs carry the carbody as ours do (the same static force), and ride differently
    assert swapped["static"]["wheel_loads_sum_n"] == pytest.approx(ours["static"]["wheel_loads_sum_n"], rel=1e-3)
    assert swapped["wz_vertical_mean"] > 1.0 and swapped["wz_vertical_mean"] < 5.0
    assert abs(swapped["wz_vertical_mean"] - ours["wz_vertical_mean"]) > 1e-3


def test_every_interface_mismatch_is_reported_at_once(tmp_path):
    broken = [p for p in PORTS if p[0] != "rollAngle"]                             # a missing input
    broken = [(n, vr, c, "kN" if n == "f[3]" else u) for n, vr, c, u in broken]     # a wrong unit
    broken = [(n, vr, "output" if n == "v_rel[2]" else c, u) for n, vr, c, u in broken]  # a wrong causality
    fmu = linear_air_spring(tmp_path, broken, name="BrokenAirSpring")
    scenario = swapping_scenario(tmp_path, fmu, {**PARAMETERS, "stiffness": 1.0})      # a parameter it lacks
    with pytest.raises(InterfaceError) as e:
        run_scenario(load_scenario(scenario, SHORT), tmp_path / "out", show_progress=False)
    text = str(e.value)
    assert f"{scenario}:" in text and "BrokenAirSpring.fmu cannot stand for AirSpring" in text
    assert "'rollAngle'" in text and "missing" in text
    assert "'f[3]'" in text and "is in kN, expected N" in text
    assert "'v_rel[2]'" in text and "is an output, expected an input" in text
    assert "parameter 'stiffness'" in text
    assert not (tmp_path / "out" / "summary.json").exists()


def test_a_swap_of_an_unknown_unit_or_a_missing_file_is_named(tmp_path):
    fmu = linear_air_spring(tmp_path)
    path = swapping_scenario(tmp_path, fmu, unit="AirSprng")
    with pytest.raises(ScenarioError, match="no unit 'AirSprng' to swap; did you mean 'AirSpring'"):
        run_scenario(load_scenario(path, SHORT), tmp_path / "out", show_progress=False)
    path = swapping_scenario(tmp_path, tmp_path / "nowhere.fmu")
    with pytest.raises(ScenarioError, match=r"swapped.toml:\d+: units.AirSpring.fmu: file not found"):
        run_scenario(load_scenario(path, SHORT), tmp_path / "out", show_progress=False)
