"""The effects catalogue: each effect a real extension of its unit, added to a scenario in one line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from railcosim.scenario.effects import CATALOGUE, effects_markdown, present_values, with_effects
from railcosim.common.paths import scenarios_dir
from railcosim.scenario.files import ScenarioError, load_scenario
from railcosim.fmi.units import Unit

ROOT = Path(__file__).resolve().parents[1]
M, G, A = 33142.0, 9.81, 9.5


def _scenario(tmp_path, text: str):
    p = tmp_path / "s.toml"
    p.write_text(f'extends = "{scenarios_dir() / "straight-80kmh.toml"}"\n{text}')
    return load_scenario(p)


def test_docs_hold_the_catalogue_as_the_code_has_it():
    assert effects_markdown() in (ROOT / "docs" / "effects.md").read_text()


def test_one_line_puts_the_effect_into_the_units_tables(tmp_path):
    s = _scenario(tmp_path, '[effects]\ncarbody_bending = { frequency = "9.5 Hz", damping = 0.03 }\n'
                            'damper_blowoff = { knee_velocity = "40 mm/s", ratio = 0.25 }\n')
    assert s.data["carbody"]["bending.frequency"] == 9.5 and s.data["carbody"]["bending.damping"] == 0.03
    bogie = s.data["bogie"]
    a1 = 61375.0
    for law in ("verticalDamper", "lateralDamper"):  # the blow-off in both kinds of secondary damper
        assert bogie[f"{law}.knee"] == pytest.approx(0.04)
        assert bogie[f"{law}.a2"] == pytest.approx(0.25 * a1)
        # continuous at the knee
        assert bogie[f"{law}.a2"] * 0.04 + bogie[f"{law}.b2"] == pytest.approx(a1 * 0.04)
    assert present_values("carbody_bending", s.data)["frequency"] == 9.5
    assert present_values("damper_blowoff", s.data) == pytest.approx({"knee_velocity": 0.04, "ratio": 0.25})
    # the model before the effects: the scenario as written, without them
    before = with_effects(s, {}, without=True)
    assert present_values("carbody_bending", before.data) is None


@pytest.mark.parametrize("line, words", [
    ("carbody_bendin = { frequency = 9.0 }", ["effects.carbody_bendin", "did you mean 'carbody_bending'"]),
    ("carbody_bending = { frequncy = 9.0 }", ["no parameter 'frequncy'", "did you mean 'frequency'"]),
    ("carbody_bending = { frequency = 90.0 }", ["frequency = 90 Hz is outside the range [5, 25] Hz"]),
    ('carbody_bending = { frequency = "9 mm" }', ["frequency is in Hz"]),
    ("wheel_out_of_roundness = { order = 2.5 }", ["order is a whole number"]),
])
def test_a_wrong_effect_line_is_named_with_its_file_and_line(tmp_path, line, words):
    with pytest.raises(ScenarioError) as e:
        _scenario(tmp_path, f"[effects]\n{line}\n")
    text = str(e.value)
    assert "s.toml:3" in text, text
    for w in words:
        assert w in text, text


def test_the_blowoff_keeps_each_laws_own_rate_and_is_found_in_either(tmp_path):
    s = _scenario(tmp_path, '[bogie]\n"lateralDamper.a1" = 40000.0\n"lateralDamper.a2" = 40000.0\n'
                            '"lateralDamper.b2" = 0.0\n"lateralDamper.a3" = 40000.0\n"lateralDamper.b3" = 0.0\n'
                            '"verticalDamper.a2" = 61375.0\n"verticalDamper.b2" = 0.0\n'
                            '"verticalDamper.a3" = 61375.0\n"verticalDamper.b3" = 0.0\n')
    assert present_values("damper_blowoff", s.data) is None  # both laws linear: the model lacks it
    bogie = with_effects(s, {"damper_blowoff": {"knee_velocity": 0.1, "ratio": 0.5}}).data["bogie"]
    assert bogie["verticalDamper.a2"] == pytest.approx(0.5 * 61375.0)
    assert bogie["lateralDamper.a2"] == pytest.approx(0.5 * 40000.0)
    assert bogie["lateralDamper.b2"] == pytest.approx(0.5 * 40000.0 * 0.1)
    # a blow-off of the lateral dampers alone, given by their law: the model holds it
    lateral = dict(s.data, bogie={**s.data["bogie"], "lateralDamper.knee": 0.1, "lateralDamper.a2": 20000.0,
                                  "lateralDamper.b2": 2000.0})
    assert present_values("damper_blowoff", lateral) == pytest.approx({"knee_velocity": 0.1, "ratio": 0.5})


def test_an_effect_and_the_scenario_setting_the_same_value_differently_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match=r"s.toml:3: effects.carbody_bending: sets carbody.\"bending.frequency\" = "
                                            r"9.5, which the scenario sets to 11.0 at .*s.toml"):
        _scenario(tmp_path, '[effects]\ncarbody_bending = { frequency = 9.5, damping = 0.03 }\n'
                            '[carbody]\n"interface.x" = 9.5\n"bending.frequency" = 11.0\n')


def test_every_effect_has_a_signature_and_fitted_parameters_within_its_own():
    for e in CATALOGUE.values():
        names = {p.name for p in e.parameters}
        assert e.fitted and set(e.fitted) <= names
        for p in e.parameters:
            assert p.low < p.high and p.low <= p.guess <= p.high, (e.name, p.name)


def _zero_crossing_frequency(x: np.ndarray, fs: float) -> float:
    s = np.signbit(x)
    crossings = np.flatnonzero(s[1:] != s[:-1])
    return (len(crossings) - 1) / 2 / ((crossings[-1] - crossings[0]) / fs)


def test_the_bending_mode_rings_at_its_frequency_and_moves_centre_and_ends_in_anti_phase(carbody_fmu):
    f, zeta, h = 10.0, 0.01, 1e-4
    with Unit.open(carbody_fmu) as u:
        u.initialize({"bending.frequency": f, "bending.damping": zeta},
                     inputs={"front.f[3]": M * G / 2, "rear.f[3]": M * G / 2})
        mid, end, q = [], [], []
        for k in range(int(1.0 / h)):
            pulse = 5000.0 if k < 10 else 0.0  # both pivots pushed up: bounce and the mode, no pitch
            u.set({"front.f[3]": M * G / 2 + pulse, "rear.f[3]": M * G / 2 + pulse})
            u.step(h)
            out = u.get(["sensor[2].a[3]", "sensor[1].a[3]", "bending.q"])
            mid.append(out["sensor[2].a[3]"]), end.append(out["sensor[1].a[3]"]), q.append(out["bending.q"])
        modal_mass = u.get(["bending.modalMass"])["bending.modalMass"]
    mid, end = np.array(mid[20:]), np.array(end[20:])
    assert _zero_crossing_frequency(mid, 1 / h) == pytest.approx(f * math.sqrt(1 - zeta ** 2), rel=0.01)
    assert np.corrcoef(mid, end)[0, 1] < -0.99  # the pivots (near the ends) against the centre
    # modal mass of a free-free uniform beam (Blevins table 8-1: the shape squared integrates to L when it is 2 at
    # the ends), its shape scaled to 1 at the centre: m / phi(L/2)^2
    b = 4.730040745 / 2
    centre = math.cosh(b) + math.cos(b) - 0.982502215 * (math.sinh(b) + math.sin(b))
    assert modal_mass == pytest.approx(M / centre ** 2, rel=1e-6)


def test_a_rigid_carbody_has_no_bending_state_moving(carbody_fmu):
    with Unit.open(carbody_fmu) as u:
        u.initialize(inputs={"front.f[3]": M * G / 2 + 1000.0, "rear.f[3]": M * G / 2})
        for _ in range(200):
            u.step(1e-3)
        assert u.get(["bending.q", "bending.qd"]) == {"bending.q": 0.0, "bending.qd": 0.0}


def test_the_plain_air_spring_has_no_air_column(air_spring_fmu):
    with Unit.open(air_spring_fmu) as u:
        u.initialize({"pipeFlow": False})
        plain = u.get(["M", "Kvz", "Cz", "Kez"])
    with Unit.open(air_spring_fmu) as u:
        u.initialize({})
        full = u.get(["M", "Kvz", "Cz", "Kez"])
    assert plain["M"] == plain["Kvz"] == plain["Cz"] == 0.0
    assert full["M"] > 0 and full["Kvz"] > 0 and plain["Kez"] == full["Kez"]


def test_an_out_of_round_wheel_loads_the_rail_at_its_rotation_harmonic(contact_fmu):
    order, amplitude, h = 3, 1e-4, 2e-4
    load = 80000.0  # N, the primary's load on the wheelset
    with Unit.open(contact_fmu) as u:
        u.initialize({"outOfRound.order": order, "outOfRound.amplitude": amplitude}, inputs={"primary.f[3]": -load})
        V, r0 = u.get(["speed", "rollingRadius"]).values()
        q = []
        for _ in range(int(1.0 / h)):
            u.step(h)
            q.append(u.get(["wheel[1].Q"])["wheel[1].Q"])
    q = np.array(q[1000:]) - np.mean(q[1000:])
    spectrum = np.abs(np.fft.rfft(q * np.hanning(len(q))))
    f = np.fft.rfftfreq(len(q), h)
    assert f[np.argmax(spectrum)] == pytest.approx(order * V / (2 * math.pi * r0), abs=1.5)
    assert np.std(q) > 1000.0  # N: 0.1 mm against the contact and the rail bed is felt


def test_the_benchmarks_hidden_truths_lie_inside_the_ranges_they_are_fitted_over():
    """A truth at the end of its range cannot be fitted: least squares starts inside it, the simplex keeps off it,
    and a fit that found it would be warned about as stopped by its range. The 2 mm buffer gap once sat on the
    gap's lower end, and its fit stopped 15 % high (docs/measurements.md)."""
    import importlib.util

    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10: the package's own fallback (pyproject.toml)
        import tomli as tomllib

    from railcosim.common.quantities import to_si
    from railcosim.measure.fits import _periodic, _to_x, fitted_parameters

    spec = importlib.util.spec_from_file_location("hidden_effects", ROOT / "benchmarks" / "hidden_effects.py")
    benchmark = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(benchmark)
    checked = []
    for case, (_, line, *_) in benchmark.CASES.items():
        if line is None:
            continue
        for name, values in tomllib.loads(line).items():
            for p in fitted_parameters(name):
                if p.integer or _periodic(p) or p.name not in values:
                    continue
                value = values[p.name]
                x = _to_x(p, to_si(value, p.unit) if isinstance(value, str) else float(value))
                assert 0.05 <= x <= 0.95, f"{case}: {name}.{p.name} = {value} lies at {x:.3f} of {p.low:g}-{p.high:g}"
                checked.append((case, p.name))
    assert len(checked) >= 20  # every hidden effect's main parameter, and most of the others
