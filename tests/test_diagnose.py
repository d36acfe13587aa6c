"""The diagnosis on synthetic measurements: a truth model with one hidden effect (parameters the diagnosis is not
told), sensor noise, an unknown start and small mismatches in other parameters. The hidden effect must be ranked
first, and adding it with the fitted parameters must halve the overall error and bring Wz within 3 % of the
measured value. A control case without an effect must claim none."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from railcosim.cli import main
from railcosim.paths import scenarios_dir
from railcosim.scenario import load_scenario
from railcosim.synthetic import synthesize

MAP = scenarios_dir() / "measured-80kmh.toml"
# small mismatches of the truth against the model: a carbody 3 % heavier, a primary 4 % softer
MISMATCH = '[carbody]\nmass = 34136.0\n[bogie]\n"primary.kz" = 655459.0\n'
LINEAR_DAMPERS = ('[bogie]\n"secondaryDamper.a2" = 61375.0\n"secondaryDamper.a3" = 61375.0\n'
                  '"secondaryDamper.b2" = 0.0\n"secondaryDamper.b3" = 0.0\n')


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _case(tmp_path: Path, baseline_tables: str, effect_line: str, speeds=(80.0,), seed: int = 3):
    """The model (the map's scenario with *baseline_tables*) and records of its truth (the model, the mismatches
    and the hidden effect) at *speeds* (km/h)."""
    model = _write(tmp_path / "model.toml", f'extends = "{MAP}"\n{baseline_tables}')
    truth = _write(tmp_path / "truth.toml", f'extends = "{model}"\n{effect_line}\n{MISMATCH}')
    records = []
    for k, v in enumerate(speeds):
        records.append(synthesize(load_scenario(truth, [f"simulation.speed_kmh={v}"]),
                                  tmp_path / f"record_{v:g}kmh.csv", seed=seed + k))
    return model, records


def _diagnose(model: Path, records: list[Path], out: Path, capsys, effects: str | None = None) -> dict:
    extra = ["--effects", effects] if effects else []
    assert main(["diagnose", str(model), *map(str, records), "--out", str(out), "--quiet", *extra]) == 0
    print(capsys.readouterr().out)
    return json.loads((out / "summary.json").read_text())


def _add_and_compare(summary: dict, records: list[Path], out: Path, capsys) -> dict:
    """What a user does next: compare the scenario with the effect added (the diagnosis wrote it)."""
    with_effect = out.parent / "diagnosis" / next(f for f in summary["files"] if f.startswith("with_"))
    assert with_effect.read_text().count("\n[effects]\n") == 1
    assert main(["compare", str(with_effect), *map(str, records), "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    return json.loads((out / "summary.json").read_text())


def _accept(summary: dict, effect: str, after: dict) -> None:
    assert summary["claimed"] == effect, summary["verdict"]
    assert summary["ranking"][0]["name"] == effect
    assert after["error_ratio"] <= 0.5, after["error_ratio"]
    for direction, w in after["wz"].items():
        assert abs(w["relative_error"]) <= 0.03, (direction, w)


def test_wheel_out_of_roundness_found_at_two_speeds(tmp_path, capsys):
    # against the catalogue's other effect with a sharp spectral peak, the bending mode (two records refitted by
    # two candidates: a third of the whole catalogue's time; benchmarks/hidden_effects.py runs this case against
    # the whole catalogue)
    model, records = _case(tmp_path, "", '[effects]\nwheel_out_of_roundness = { order = 4, amplitude = "0.15 mm", '
                                         'phase_1 = 0.7, phase_2 = -1.9 }', speeds=(80.0, 56.0))
    summary = _diagnose(model, records, tmp_path / "diagnosis", capsys,
                        effects="wheel_out_of_roundness,carbody_bending")
    assert [c["name"] for c in summary["ranking"]] == ["wheel_out_of_roundness", "carbody_bending"]
    assert summary["evidence"]["moves_with_speed"] is True
    assert summary["claimed_values"]["order"] == 4
    _accept(summary, "wheel_out_of_roundness", _add_and_compare(summary, records, tmp_path / "after", capsys))


def test_damper_blow_off_found_against_a_linear_damper_model(tmp_path, capsys):
    # the knee at 40 mm/s (60 mm/s before the dampers had their end bushes: in series with the bushes the dashpot
    # moves less than the carbody against the frame at the bogie's 5-12 Hz, the blow-off at 60 mm/s engages less
    # often, and its fit left 0.61 of the error against these mismatches; at 40 mm/s it leaves 0.48)
    model, records = _case(tmp_path, LINEAR_DAMPERS,
                           '[effects]\ndamper_blowoff = { knee_velocity = "40 mm/s", ratio = 0.35 }')
    summary = _diagnose(model, records, tmp_path / "diagnosis", capsys)
    _accept(summary, "damper_blowoff", _add_and_compare(summary, records, tmp_path / "after", capsys))
    assert summary["claimed_values"]["knee_velocity"] == pytest.approx(0.04, rel=0.3)


def test_friction_in_the_suspension_found(tmp_path, capsys):
    model, records = _case(tmp_path, "",
                           '[effects]\nsuspension_friction = { force = "3.5 kN", stiffness = "1.5e6 N/m" }')
    summary = _diagnose(model, records, tmp_path / "diagnosis", capsys)
    _accept(summary, "suspension_friction", _add_and_compare(summary, records, tmp_path / "after", capsys))


def test_no_effect_is_claimed_when_the_truth_has_none(tmp_path, capsys):
    model, records = _case(tmp_path, "", "")
    summary = _diagnose(model, records, tmp_path / "diagnosis", capsys)
    assert summary["claimed"] is None, summary["verdict"]
    assert summary["verdict"].startswith("No candidate explains the residual")
    assert not [f for f in summary["files"] if f.startswith("with_")]  # no scenario with an effect to add


def _crash_on_bending(name, scenario, target, start, max_evaluations):
    if name == "carbody_bending":
        raise RuntimeError("killed half way")
    return _real_fit(name, scenario, target, start, max_evaluations)


from railcosim import diagnose as _diagnose_module  # noqa: E402

_real_fit = _diagnose_module.fit_candidate


def test_a_diagnosis_killed_half_way_resumes_with_the_refits_it_finished(tmp_path, monkeypatch, capsys):
    from railcosim.diagnose import diagnose_scenario

    record = Path(__file__).resolve().parents[1] / "data" / "measurements" / "ride-test-80kmh.csv"
    scenario = load_scenario(MAP)
    out = tmp_path / "diagnosis"
    kwargs = dict(workers=1, candidates=["lateral_buffer", "carbody_bending"], show_progress=False,
                  max_evaluations=3)
    monkeypatch.setattr(_diagnose_module, "fit_candidate", _crash_on_bending)  # the workers are forked from here
    with pytest.raises(RuntimeError, match="killed half way"):
        diagnose_scenario(scenario, [record], out, **kwargs)
    assert not out.exists() and len(list(tmp_path.glob(".diagnosis.refits/*-lateral_buffer.json"))) == 1
    monkeypatch.setattr(_diagnose_module, "fit_candidate", _real_fit)
    capsys.readouterr()
    summary = diagnose_scenario(scenario, [record], out, **kwargs)
    assert "resuming: 1 of 2 refits done before" in capsys.readouterr().err
    assert {c["name"] for c in summary["ranking"]} == {"lateral_buffer", "carbody_bending"}
    assert not (tmp_path / ".diagnosis.refits").exists()  # written out: the checkpoint goes


def test_a_fit_at_the_end_of_its_range_is_no_explanation():
    """A fitted value pinned at its range's end says the data ask for something the effect cannot be: such a
    candidate is not claimed and ranks after the others (diagnose._at_bound)."""
    from railcosim.diagnose import _at_bound

    pinned = _at_bound("suspension_friction", {"force": 150.0, "stiffness": 2e7})
    assert len(pinned) == 1 and pinned[0].startswith("stiffness = 2e+07 at the end of")
    assert _at_bound("suspension_friction", {"force": 3500.0, "stiffness": 1.5e6}) == []
    assert _at_bound("carbody_bending", {"frequency": 11.3, "damping": 0.035}) == []
    assert _at_bound("wheel_out_of_roundness", {"order": 2, "amplitude": 1e-4, "phase_2": math.pi}) == []  # a turn


def test_the_held_out_figure_is_an_error_ratio_like_the_in_sample_one():
    """diagnose._cross_validation gives the held-out error over the baseline's in the unit of error_ratio (the
    square root of the RSS ratio), so the verdict's two figures can be read side by side."""
    from railcosim.diagnose import CLAIM, _cross_validation

    baseline = [4.0, 4.0, 4.0]
    # two evaluated sets: the second is best on every block, with a quarter of the baseline's RSS
    log = [(None, None, [4.0, 4.0, 4.0]), (None, None, [1.0, 1.0, 1.0])]
    ratio, better = _cross_validation(log, baseline)
    assert ratio == pytest.approx(0.5) and better == 3  # sqrt(3 / 12), not 3 / 12
    assert CLAIM["cv_ratio"] == pytest.approx(math.sqrt(0.85), abs=0.005)
