"""The calibration stated in the default scenario is the one its derivation gives."""

import pytest

from railcosim.airspring.calibration import calibrate
from railcosim.cli import main
from railcosim.common.paths import scenarios_dir
from railcosim.scenario.files import load_scenario, unit_parameters
from railcosim.airspring.rig import calculated_parameters


def test_default_scenario_matches_its_calibration():
    assert main(["calibrate", str(scenarios_dir() / "airspring-normal.toml"), "--check"]) == 0


def test_calibrated_unit_at_the_reference_is_the_tested_unit(air_spring_fmu):
    scenario = load_scenario(scenarios_dir() / "airspring-normal.toml")
    params = unit_parameters(scenario, "air_spring", "AirSpring")
    reference = unit_parameters(scenario, "calibration.reference", "AirSpring")
    got = calculated_parameters(air_spring_fmu, {**params, **reference})
    tested = calculated_parameters(air_spring_fmu, {"useTestedSet": True})
    for k in ("M", "Kez", "Kvz", "Cz"):
        assert abs(got[k] / tested[k] - 1) < 1e-6, k


def test_check_fails_when_the_scenario_drifts(capsys):
    code = main(["calibrate", str(scenarios_dir() / "airspring-normal.toml"), "--check",
                 "--set", "air_spring.polytropicIndex=1.3"])
    assert code == 1
    assert "differs from its calibration" in capsys.readouterr().err


def test_calibration_factors_are_tested_over_estimated(air_spring_fmu):
    # at the Table 2 geometry with n = 1.4: eq. (6) gives M = 133.412 kg (hand-computed in test_air_spring), so
    # calibration.M = 198.385 / 133.412; the slope makes Kez the tested 461.629 kN/m
    import math

    cal = calibrate(air_spring_fmu, {"polytropicIndex": 1.4, "referencePipeVelocity": 1.0},
                    {"pipeLength": 3.2, "pipeDiameter": math.sqrt(4 * 0.001359 / math.pi), "reservoirVolume": 0.04})
    assert cal.factors["calibration.M"] == pytest.approx(198.385 / 133.412, rel=2e-5)
    assert cal.estimate["Kez"] == pytest.approx(461629.0, rel=1e-9)
    # Cz at v_ref = 1 m/s was hand-computed as 2467.4 for dAe/dz-independent eq. (9)
    assert cal.factors["calibration.Cz"] == pytest.approx(11508.0 / 2467.4, rel=2e-5)


def test_calibrate_reports_when_no_slope_fits(air_spring_fmu):
    with pytest.raises(ValueError, match="no dAe/dz"):
        calibrate(air_spring_fmu, {"auxiliaryStiffness": 300000.0}, {"pipeLength": 3.2})
