"""The car's modes and its linear stability (railcosim.vehicle.modes): the mode table against the nonlinear car in the time
domain, the finite-difference step study, the linear critical speed against a run above and below it, and the
modes in the measurement loop."""

from __future__ import annotations

import json

import numpy as np
import pytest

from railcosim.cli import main
from railcosim.common.paths import scenarios_dir
from railcosim.scenario.files import load_scenario

FLAGSHIP = scenarios_dir() / "straight-80kmh.toml"


@pytest.fixture(scope="module")
def modes_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("modes")
    assert main(["modes", str(FLAGSHIP), "--out", str(out)]) == 0
    return out, json.loads((out / "summary.json").read_text())


def test_the_mode_table_and_its_files(modes_run):
    out, summary = modes_run
    assert summary["speed_kmh"] == 80.0
    names = [m["name"] for m in summary["modes"]]
    # the carbody's rigid modes, each found once by its energy
    for name in ("carbody bounce", "carbody pitch", "carbody yaw", "carbody lateral", "carbody longitudinal"):
        assert name in names, name
    freqs = [m["frequency_hz"] for m in summary["modes"]]
    assert freqs == sorted(freqs)
    table = (out / "modes.md").read_text()
    assert "| carbody bounce |" in table and "Impulse check" in table
    for name in summary["files"]:
        assert (out / name).stat().st_size > 1000, name
    assert len([f for f in summary["files"] if f.startswith("shapes/")]) == len(summary["modes"])
    # the steady state is one: what is left of dx/dt is far below any motion of the ride
    assert summary["steady_state_residual"] < 1e-4


def test_the_carbody_rigid_modes_ring_in_the_nonlinear_car_at_the_tables_frequency_and_damping(modes_run):
    _, summary = modes_run
    rigid = [r for r in summary["impulse_check"] if r["rigid_mode"]]
    assert {r["mode"] for r in rigid} >= {"carbody bounce", "carbody pitch", "carbody yaw", "carbody lateral"}
    for r in rigid:
        assert abs(r["frequency_error"]) < 0.03, r
        assert abs(r["damping_ratio_error"]) < 0.03, r
        assert r["fit_residual"] < 0.05, r  # one mode rings: the release excited nothing else


def test_the_finite_difference_step_does_not_move_the_modes(modes_run):
    _, summary = modes_run
    finer = next(r for r in summary["step_study"] if r["eps"] == 1e-7)
    assert finer["max_frequency_change"] < 0.01
    assert finer["max_damping_ratio_change"] < 0.01


def test_the_bounce_mode_against_a_hand_estimate(modes_run, air_spring_fmu):
    """The bounce from a one-mass estimate that shares nothing with the linearisation: the carbody on both bogies,
    each two air springs (their dynamic stiffness at the bounce frequency, from the rig on the unit alone) in
    series with four primary coil springs. The estimate leaves out the dampers' end bushes and the bogies' mass
    (docs/verification.md: 1.095 Hz against the table's 1.151 Hz)."""
    import math

    from railcosim.airspring.rig import RigSettings, frequency_response, rig_job
    from railcosim.vehicle.car import _default

    _, summary = modes_run
    bounce = next(m for m in summary["modes"] if m["name"] == "carbody bounce")
    air = rig_job(load_scenario(scenarios_dir() / "airspring-normal.toml")).configurations[0][1]
    k_air = frequency_response(air_spring_fmu, air, RigSettings(amplitude=1e-3, frequencies=[bounce["frequency_hz"]]))
    per_bogie = 1.0 / (1.0 / (2 * k_air.stiffness[0]) + 1.0 / (4 * _default("Bogie", "primary.kz")))
    estimate = math.sqrt(2 * per_bogie / _default("Carbody", "mass")) / (2 * math.pi)
    assert bounce["frequency_hz"] == pytest.approx(estimate, rel=0.08)
    assert 0.25 < bounce["damping_ratio"] < 0.4


def test_the_linear_critical_speed_and_the_nonlinear_car_either_side_of_it():
    from railcosim.vehicle import modes

    scenario = load_scenario(FLAGSHIP)
    smap = modes.stability_map(scenario, [560.0, 600.0, 640.0, 680.0])
    assert smap.critical_kmh is not None and 600.0 < smap.critical_kmh < 640.0
    assert smap.unstable_mode.startswith("wheelsets lateral")
    # in the time domain: released along the least-damped mode, the nonlinear car's oscillation decays below the
    # linear critical speed and grows above it
    for speed, sign in ((580.0, 1.0), (660.0, -1.0)):
        def work(master, lib, speed=speed):
            lin = modes._linearise(master, lib, speed, 1e-6, (), 40.0)
            return modes.impulse_check(lib, lin, modes=[lin.least_damped()], periods=6)[0]

        r = modes.with_car(scenario, speed, work)
        assert np.sign(r["damping_ratio"]) == sign and np.sign(r["fitted_damping_ratio"]) == sign, (speed, r)
        assert abs(r["fitted_frequency_hz"] - r["frequency_hz"]) < 0.01 * r["frequency_hz"]


def test_stability_command_reports_the_linear_critical_speed(tmp_path, capsys):
    assert main(["stability", str(FLAGSHIP), "--speeds", "560:680:40", "--out", str(tmp_path), "--quiet"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert 600.0 < summary["linear_critical_speed_kmh"] < 640.0
    assert (tmp_path / "root_locus.png").stat().st_size > 1000
    assert "linear critical speed" in capsys.readouterr().out


@pytest.mark.parametrize("bad", ["300:100:10", "a:b:c", "100:300", "100:1200:10"])
def test_stability_refuses_a_bad_speed_range(bad, capsys):
    with pytest.raises(SystemExit) as e:
        main(["stability", str(FLAGSHIP), "--speeds", bad])
    assert e.value.code == 2
    assert "--speeds" in capsys.readouterr().err


def test_compare_names_the_bending_peak_as_no_mode_of_the_model(tmp_path):
    """The shipped record was made with a carbody bending mode at 11.3 Hz (docs/measurements.md), which the
    scenario's model lacks: the worst residual is put down to no mode of the model, at the bending frequency."""
    from railcosim.common.paths import project_root

    record = project_root() / "data" / "measurements" / "ride-test-80kmh.csv"
    assert main(["compare", str(scenarios_dir() / "measured-80kmh.toml"), str(record), "--out", str(tmp_path),
                 "--quiet"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    worst = summary["worst_cells"][0]
    assert worst["channel"] == "floor_mid_z"
    assert worst["mode"] is None and worst["mode_says"].startswith("no mode of the model within 10%")
    assert worst["peak_hz"] == pytest.approx(11.3, rel=0.05)
    # a residual at a mode the model has is put down to it
    assert any(c["mode"] for c in summary["worst_cells"])
    assert any(m["name"] == "carbody bounce" for m in summary["model_modes"])
    assert "the model's modes" in (tmp_path / "report.html").read_text()


def test_a_swapped_unit_is_refused_by_name(tmp_path, air_spring_fmu):
    from railcosim.vehicle.modes import linearise

    scenario = tmp_path / "swapped.toml"
    scenario.write_text(f'extends = "{FLAGSHIP}"\n[units.AirSpring]\nfmu = "{air_spring_fmu}"\n')
    with pytest.raises(ValueError, match="swaps AirSpring for"):
        linearise(load_scenario(scenario))
