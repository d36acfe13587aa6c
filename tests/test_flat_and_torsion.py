"""Two effects of the catalogue (docs/effects.md): a wheel flat (TrackContact ``flat.*``) and the carbody's first
torsional mode (Carbody ``torsion.*``): their physics in the units, off by default, refused when wrong, and in a run
of the car."""

from __future__ import annotations

import math

import numpy as np
import pytest

from railcosim.fmi.units import Unit, UnitError

M, G = 33142.0, 9.81
LOAD = 80000.0  # N, the primary's load on a wheelset


def _deficit(x: np.ndarray, length: float, depth: float) -> np.ndarray:
    """Wu & Thompson's rounded flat: the radius deficit at the arc x past the flat's leading end."""
    return np.where((x >= 0) & (x < length), 0.5 * depth * (1 - np.cos(2 * math.pi * x / length)), 0.0)


def _run_contact(fmu, parameters: dict, duration: float, h: float, names: list[str]) -> np.ndarray:
    with Unit.open(fmu) as u:
        u.initialize(parameters, inputs={"primary.f[3]": -LOAD})
        rows = []
        for _ in range(int(round(duration / h))):
            u.step(h)
            rows.append(list(u.get(names).values()))
    return np.array(rows)


def test_a_flat_dips_the_wheel_by_its_formula_once_per_turn(contact_fmu):
    length, h = 0.05, 1e-4
    with Unit.open(contact_fmu) as u:
        u.initialize({"flat.wheel": 1, "flat.length": length, "integrator.stepSize": h},
                     inputs={"primary.f[3]": -LOAD})  # the rolling radius is that of the static position
        V, r0, R, d = u.get(["speed", "rollingRadius", "nominalRadius", "flat.effectiveDepth"]).values()
    assert d == pytest.approx(length ** 2 / (16 * R), rel=1e-12)  # the depth that goes with a rounded flat
    start = 0.5  # rad the wheel turns before the flat reaches the rail
    rows = _run_contact(contact_fmu, {"flat.wheel": 1, "flat.length": length, "flat.angle": start,
                                      "integrator.stepSize": h}, 0.4, h,
                        ["rotationAngle", "wheel[1].dr", "wheel[2].dr", "wheel[1].Q"])
    theta, dr, dr_right, q = rows.T
    x = r0 * np.mod(theta - start, 2 * math.pi)
    assert np.max(np.abs(dr + _deficit(x, length, d))) < 1e-12 * d + 1e-15  # the shape, at the contact
    assert dr.min() == pytest.approx(-d, rel=1e-3) and not dr_right.any()   # on the left wheel only
    # once per turn: the flat reaches the rail every 2 pi r0 / V
    t = h * np.arange(1, len(dr) + 1)
    on = dr < 0
    arrivals = t[1:][on[1:] & ~on[:-1]]
    assert len(arrivals) == 4
    assert np.diff(arrivals) == pytest.approx(2 * math.pi * r0 / V, abs=1.5 * h)
    # at 80 km/h the wheel cannot follow a 0.36 mm flat in 2 ms: it leaves the rail (Q = 0, no error), then strikes it
    static = q[np.flatnonzero(t < arrivals[0] - 0.002)[-1]]
    for a in arrivals:
        during = (t >= a) & (t < a + 0.01)
        assert q[during].min() == 0.0 and q[during].max() > 3 * static


def test_a_flat_at_walking_pace_lowers_the_wheelset_by_the_deficit(contact_fmu):
    """Quasi-static (the flat passes in 0.1 s, the wheelset on the rail rings above 100 Hz): the loads stay, so the
    approaches and the rails' deflections stay, and the left wheel sinks by the formula's deficit, the right not
    (the wheelset rolls; as it does, it shifts a little sideways on the profiles, which the tolerance allows)."""
    length, depth, h = 0.05, 4e-4, 1e-3
    rows = _run_contact(contact_fmu, {"speed": 0.5, "flat.wheel": 1, "flat.length": length, "flat.depth": depth,
                                      "flat.angle": 0.02}, 0.15, h, ["wheel[1].dr", "r[3]", "phi[1]"])
    dr, z, roll = rows.T
    b = 0.75  # contactHalfDistance: the wheels' contacts at y = +-b
    inside = dr < -0.2 * depth
    assert inside.sum() > 50
    assert np.max(np.abs((z + b * roll - dr)[inside])) < 0.05 * depth
    assert np.max(np.abs((z - b * roll)[inside])) < 0.08 * depth


def test_no_flat_leaves_the_unit_as_it_was(contact_fmu):
    names = ["wheel[1].Q", "wheel[2].Q", "wheel[1].penetration", "r[3]", "axleBox.a[3]", "wheel[1].dr"]
    h = 2e-4
    plain = _run_contact(contact_fmu, {}, 0.05, h, names)
    assert not plain[:, -1].any()
    # the flat's values without a flat.wheel, and a flat on another axle's wheel: bit for bit the round wheels
    for parameters in ({"flat.length": 0.08, "flat.depth": 1e-3, "flat.angle": 0.0},
                       {"flat.wheel": 3, "flat.length": 0.05, "flat.angle": 0.0, "integrator.stepSize": h}):
        assert np.array_equal(_run_contact(contact_fmu, parameters, 0.05, h, names), plain)


def test_the_torsion_mode_rings_at_its_frequency_with_its_damping(carbody_fmu):
    from scipy.signal import find_peaks

    f, zeta, h = 12.0, 0.03, 2e-4
    with Unit.open(carbody_fmu) as u:
        u.initialize({"torsion.frequency": f, "torsion.damping": zeta, "integrator.stepSize": h, "sensor[1].y": 1.2},
                     inputs={"front.f[3]": M * G / 2, "rear.f[3]": M * G / 2})
        assert u.get(["torsion.modalInertia", "inertia[1]"]) == pytest.approx(
            {"torsion.modalInertia": 15000.0, "inertia[1]": 30000.0})  # I_xx / 2: sin^2 over the length
        rows = []
        for k in range(int(1.0 / h)):
            pulse = 20000.0 if k < 5 else 0.0  # opposite roll moments at the pivots: the twist, no rigid roll
            u.set({"front.t[1]": pulse, "rear.t[1]": -pulse})
            u.step(h)
            rows.append(list(u.get(["torsion.q", "phi[1]", "front.phi[1]", "rear.phi[1]", "front.r[2]",
                                    "sensor[1].a[3]", "sensor[2].a[3]"]).values()))
    q, roll, front, rear, lateral, off_centre, centre = np.array(rows[10:]).T
    s = np.signbit(q)
    crossings = np.flatnonzero(s[1:] != s[:-1])
    fd = (len(crossings) - 1) / 2 / ((crossings[-1] - crossings[0]) * h)
    assert fd == pytest.approx(f * math.sqrt(1 - zeta ** 2), rel=0.01)
    peaks, _ = find_peaks(q)
    decay = -np.polyfit(peaks * h, np.log(q[peaks]), 1)[0]
    assert decay / (2 * math.pi * f) == pytest.approx(zeta, rel=0.02)
    # the first impulse's answer: the modal force 2 sin(pi x_p / L) M dt over I_q w
    impulse = 2 * math.sin(math.pi * 9.5 / 25.0) * 20000.0 * 5 * h
    assert q.max() == pytest.approx(impulse / 15000.0 / (2 * math.pi * f), rel=0.1)
    assert not roll.any()
    # the pivots turn with their sections, against each other; the pivot, 0.8 m below the axis, moves sideways
    psi = math.sin(math.pi * 9.5 / 25.0)
    assert front == pytest.approx(psi * q, rel=1e-12) and rear == pytest.approx(-psi * q, rel=1e-12)
    assert lateral == pytest.approx(0.8 * psi * q, rel=1e-12)
    # a floor point off the centre line moves up and down with the twist; one at mid-car on it does not
    assert np.std(off_centre) > 1e-4 and not centre.any()


def test_a_rigid_carbody_has_no_torsion_and_turns_its_pivots_with_its_roll(carbody_fmu):
    names = ["phi[1]", "front.phi[1]", "rear.phi[1]", "w[1]", "front.w[1]", "torsion.q", "sensor[1].a[2]"]

    def run(parameters):
        with Unit.open(carbody_fmu) as u:
            u.initialize(parameters, inputs={"front.f[3]": M * G / 2, "rear.f[3]": M * G / 2})
            rows = []
            for _ in range(100):
                u.set({"front.t[1]": 3000.0, "rear.t[1]": -1000.0, "front.f[2]": 500.0})
                u.step(1e-3)
                rows.append(list(u.get(names).values()))
        return np.array(rows)

    plain = run({})
    assert np.array_equal(plain[:, 0], plain[:, 1]) and np.array_equal(plain[:, 0], plain[:, 2])
    assert np.array_equal(plain[:, 3], plain[:, 4]) and not plain[:, 5].any() and plain[:, 0].any()
    assert np.array_equal(run({"torsion.damping": 0.1, "torsion.length": 19.0}), plain)


@pytest.mark.parametrize("speed_kmh, length", [(40.0, 0.01), (80.0, 0.01), (160.0, 0.012), (200.0, 0.006)])
def test_the_car_shortens_the_contact_step_so_the_unit_takes_a_short_flat_at_any_speed(contact_fmu, speed_kmh,
                                                                                      length):
    """At 160 km/h a 12 mm flat passes in 0.27 ms: a fixed 0.1 ms step is too long (the unit refuses it); the car's
    step for the flat is shorter there, and longer at low speed, where the unit's own step will do."""
    from railcosim.vehicle.car import flat_step

    v = speed_kmh / 3.6
    table = {"flat.wheel": 1, "flat.length": length}
    h = flat_step(table, v)
    assert h == pytest.approx(min(2e-4, min(length, 0.01) / (4 * v)), rel=1e-12)
    assert flat_step({**table, "integrator.stepSize": 0.5 * h}, v) == 0.5 * h  # a shorter step of the table's stays
    with Unit.open(contact_fmu, "flat") as u:
        u.initialize({**table, "speed": v, "integrator.stepSize": h})  # taken
    if length <= 0.01 and h < 2e-4:  # the flat is the shortest: h is the longest step the unit takes for it
        with Unit.open(contact_fmu, "flat") as u:
            with pytest.raises(UnitError, match="too long for the flat"):
                u.initialize({**table, "speed": v, "integrator.stepSize": 1.01 * h})


@pytest.mark.parametrize("unit, parameters, words", [
    ("TrackContact", {"flat.wheel": 1, "flat.length": -0.01}, "Parameter flat.length"),
    ("TrackContact", {"flat.wheel": 1, "flat.length": 0.6}, "Parameter flat.length = 0.6 m is longer than"),
    ("TrackContact", {"flat.wheel": 1, "flat.depth": math.nan}, "Parameter flat.depth"),
    ("TrackContact", {"flat.wheel": 1, "flat.length": 0.02, "flat.depth": 0.01}, "Parameter flat.depth = 0.01 m"),
    ("TrackContact", {"flat.wheel": 1, "flat.length": 0.01}, "Parameter integrator.stepSize = 0.0002 s is too long "
                                                             "for the flat"),
    ("TrackContact", {"flat.wheel": -1}, "Parameter flat.wheel = -1"),
    ("TrackContact", {"axle": 0}, "Parameter axle = 0"),
    ("Carbody", {"torsion.frequency": -1.0}, "Parameter torsion.frequency"),
    ("Carbody", {"torsion.damping": math.inf}, "Parameter torsion.damping"),
    ("Carbody", {"torsion.frequency": 10.0, "torsion.length": 0.0}, "Parameter torsion.length"),
    ("Carbody", {"torsion.frequency": 200.0}, "too long for the torsion mode at 200 Hz"),
])
def test_bad_flat_or_torsion_parameters_are_refused_by_name(contact_fmu, carbody_fmu, unit, parameters, words):
    with Unit.open(contact_fmu if unit == "TrackContact" else carbody_fmu, "bad") as u:
        with pytest.raises(UnitError) as e:
            u.initialize(parameters)
    assert "returned fmi2Error" in str(e.value) and words in str(e.value), str(e.value)


def _kurtosis(x: np.ndarray) -> float:
    x = x - x.mean()
    return float(np.mean(x ** 4) / np.mean(x ** 2) ** 2)


def test_each_effect_runs_in_the_car():
    import railcosim
    from scipy.signal import welch

    short = {"duration_s": 4.0, "settle_s": 1.0, "comfort_window_s": 1.0}
    runs = {name: railcosim.simulate(railcosim.load_scenario("straight-80kmh", simulation=short,
                                                             **({"effects": effects} if effects else {})))
            for name, effects in (("plain", None), ("flat", {"wheel_flat": {"length": "40 mm"}}),
                                  ("torsion", {"carbody_torsion": {"frequency": "10 Hz", "damping": 0.03}}))}
    settled = slice(200, None)
    # the flat on the leading wheelset's left wheel: it leaves the rail and strikes it; the rear bogie's wheels not
    plain, flat = runs["plain"], runs["flat"]
    assert flat["wheelset11.wheel[1].Q"].min() == 0.0 and plain["wheelset11.wheel[1].Q"].min() > 0.0
    assert flat["wheelset11.wheel[1].Q"].max() > 3 * plain["wheelset11.wheel[1].Q"].max()
    assert flat["wheelset21.wheel[1].Q"].max() == pytest.approx(plain["wheelset21.wheel[1].Q"].max(), rel=0.01)
    assert _kurtosis(flat["wheelset11.axleBox.a[3]"][settled]) > 3 * _kurtosis(plain["wheelset11.axleBox.a[3]"][settled])
    # the twist: the ends of the floor sway against each other at the mode's frequency
    power = {}
    for name in ("plain", "torsion"):
        r = runs[name]
        f, p = welch((r["carbody.sensor[1].a[2]"] - r["carbody.sensor[3].a[2]"])[settled], fs=200, nperseg=256)
        power[name] = p[(f > 8.5) & (f < 11.5)].sum()
    assert power["torsion"] > 3 * power["plain"]


def _evidence(**over):
    from railcosim.measure.diagnose import Evidence

    base = dict(peak_hz=[11.0], peak_channel=["floor_front_y"], speeds=[22.2], moves_with_speed=None,
                location={"carbody lateral": 3.0, "carbody mid vertical": 1.0, "axle box": 1.0},
                low_frequency_share=0.1, lateral_share=0.6, kurtosis_excess=0.0, amplitude_slope=0.0,
                rotation_hz=[8.2], peak_mode=[""], roll_location={"ends": 3.0}, roll_channels=["floor_front_y",
                                                                                                "floor_rear_y"])
    return Evidence(**{**base, **over})


def test_the_torsion_signature_is_a_fixed_peak_in_the_floors_roll_at_its_ends():
    from railcosim.measure.diagnose import signature_score

    score, reason, guess = signature_score("carbody_torsion", _evidence(moves_with_speed=False))
    assert score >= 0.8 and guess == {"frequency": 11.0}, reason
    assert "stays at one frequency" in reason and "none at mid-car" in reason
    # against it: the peak on a vertical centre-line channel, the roll wrong mostly at mid-car, moving with speed
    against = signature_score("carbody_torsion", _evidence(peak_channel=["floor_mid_z"], moves_with_speed=True,
                                                           roll_location={"ends": 1.0, "mid": 3.0}))[0]
    assert against <= 0.3 < score


def test_the_flat_signature_is_every_harmonic_of_the_wheel_and_a_spiky_axle_box():
    from railcosim.measure.diagnose import signature_score

    found = signature_score("wheel_flat", _evidence(location={"axle box": 4.0, "carbody lateral": 1.0},
                                                    harmonic_share=0.8, axle_kurtosis_excess=6.0,
                                                    moves_with_speed=True))
    assert found[0] >= 0.9 and "80 % of the wheel rotation's harmonics" in found[1], found
    assert signature_score("wheel_flat", _evidence(harmonic_share=0.05, moves_with_speed=False))[0] <= 0.1
