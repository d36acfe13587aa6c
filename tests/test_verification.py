"""The wheelset of the TrackContact unit against references written elsewhere (docs/verification.md): Klingel's
kinematic wavelength, the steering of a yawed wheelset, the filtering of short-wave alignment, and the linear critical
speed of a wheelset on lateral and yaw springs (Wickens' linear model: tests/linear_wheelset.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import railcosim.vehicle.contact as C
from railcosim.fmi.build import read_unit
from railcosim.vehicle.contact.unit_table import unit_table
from railcosim.common.paths import model_description_dir
from railcosim.vehicle.wheelset import growth_rate, run_wheelset, zero_crossings


LINEAR = {"friction.kA": 1.0, "friction.kS": 1.0}  # Polach's small-creep slope is then Kalker's
CONE = 0.05  # a 1:20 coned tread (with S1002's flange) from the same unit
_START = {v.name: float(v.start) for v in read_unit(model_description_dir() / "TrackContact.xml").variables
          if v.type == "Real" and v.start is not None}
MASS = _START["mass"]  # the unit's default (Table 1)


def cone_conicity() -> float:
    """The coned wheelset's conicity Delta_r / (2 y) from the contact search's rigid contact at 0.5-1.5 mm: the
    cone's slope and the roll's share on the UIC60 crown (docs/contact.md: 1.05 lambda)."""
    from railcosim.vehicle.contact.unit_table import table_geometry

    ys = np.linspace(0.5e-3, 1.5e-3, 5)
    rc = C.rigid_contact(ys, geometry=table_geometry(0.43, CONE))
    return float(np.mean(rc.delta_r / (2 * ys)))


def klingel(r0: float, e0: float, conicity: float) -> float:
    """Klingel (1883): the kinematic wavelength L = 2 pi sqrt(r0 e0 / lambda), m."""
    return 2 * math.pi * math.sqrt(r0 * e0 / conicity)


def half_waves(run):
    """(amplitude, wavelength) of each half wave of the lateral motion after the disturbance: m, m."""
    t, y = run.time, run.y
    zc = zero_crossings(t, y)
    zc = zc[zc > 0.5]
    out = []
    for a, b in zip(zc[:-1], zc[1:]):
        sel = (t >= a) & (t <= b)
        out.append((float(np.abs(y[sel]).max()), 2 * (b - a) * run.speed))
    return out


def test_kinematic_wavelength_of_a_coned_wheelset_is_klingels():
    run = run_wheelset(5.0, 14.0, cone_slope=CONE, lateral_force=(20e3, 0.05), parameters=LINEAR)
    table = unit_table(0.43, CONE)
    e0 = float(table["lever_y"][0, 0, np.argmin(np.abs(table["y"])), np.argmin(np.abs(table["phi"]))])
    measured = np.median([L for _, L in half_waves(run)])
    assert measured == pytest.approx(klingel(run.rolling_radius, e0, cone_conicity()), rel=0.03)


def test_kinematic_wavelength_of_s1002_is_klingels_at_its_equivalent_conicity():
    """S1002/UIC60 is far from a cone: the wavelength follows the equivalent conicity (UIC 519's definition, from
    the contact search's rigid Delta_r) at each half wave's amplitude. Amplitudes from 3 mm to just below the jump
    of the contact to the flange root at 4.85 mm (docs/contact.md), where the wavelength changes fastest."""
    run = run_wheelset(5.0, 10.0, lateral_force=(100e3, 0.05), parameters=LINEAR)
    geo = C.default_geometry()
    waves = [(A, L) for A, L in half_waves(run) if 3e-3 <= A <= 4.8e-3]
    assert len(waves) >= 4
    ratios = [L / klingel(run.rolling_radius, 0.75, C.equivalent_conicity([A], geo, "wavelength")[0])
              for A, L in waves]
    assert np.all(np.abs(np.array(ratios) - 1) < 0.03), ratios


def test_a_yawed_free_wheelset_steers_back():
    """A yaw torque turns the wheelset; released, it steers: the yaw comes back through zero, and the wheelset
    moves laterally as its rolling direction says, y' = V psi (kinematic rolling), not staying yawed."""
    V = 10.0
    run = run_wheelset(V, 4.0, yaw_torque=(2000.0, 0.3), parameters=LINEAR)
    t, psi, y = run.time, run.yaw, run.y
    after = t > 0.3
    assert np.abs(psi[after]).max() < 0.5e-3  # creep resists yawing: no 23 mrad of free turning
    assert zero_crossings(t[after], psi[after]).size >= 4  # it comes back, again and again
    # kinematic rolling: the lateral velocity follows V psi
    ydot = np.gradient(y, t)
    sel = t > 1.0
    assert np.corrcoef(ydot[sel], V * psi[sel])[0, 1] > 0.9


def sine_gain(run, wavelength: float, amplitude: float) -> float:
    t, y = run.time, run.y
    w = 2 * math.pi * run.speed / wavelength
    sel = t > t[-1] - max(1.0, 2 * wavelength / run.speed)
    M = np.column_stack([np.sin(w * t[sel]), np.cos(w * t[sel]), np.ones(sel.sum())])
    c = np.linalg.lstsq(M, y[sel], rcond=None)[0]
    return float(np.hypot(c[0], c[1]) / amplitude)


@pytest.mark.parametrize("wavelength, low, high", [(1.0, 0.0, 0.3), (40.0, 0.7, 1.2)])
def test_alignment_is_followed_at_long_waves_and_filtered_at_short(wavelength, low, high):
    V, A = 22.2, 1e-3
    k = 2 * math.pi / wavelength

    def alignment(s):
        return A * np.sin(k * s), A * k * np.cos(k * s)

    run = run_wheelset(V, max(3.0, 3 * wavelength / V) + 2 * wavelength / V, k_y=2e6, k_yaw=5e6,
                       alignment=alignment)
    assert low <= sine_gain(run, wavelength, A) < high


@pytest.mark.parametrize("k_y, k_psi", [(0.2e6, 0.1e6), (1e6, 1e6), (2e6, 5e6)])
def test_critical_speed_of_a_restrained_wheelset_is_wickens(mechanics_lib, k_y, k_psi):
    """The speed of zero growth of a small disturbance (regula falsi on the growth rate in the linear range: a
    500 N push, the peaks below 1 mm) against Wickens' linear model of the same wheelset, springs, contact and
    Kalker coefficients (tests/linear_wheelset.py), within 5 %. Measured: -0.7 %, -0.4 %, -1.4 %
    (docs/verification.md). The model's state matrix with its terms off reproduces Wickens' closed form."""
    import dataclasses

    from linear_wheelset import coned_wheelset, critical_speed, simple_closed_form

    load = 100e3
    wheelset = dataclasses.replace(coned_wheelset(mechanics_lib, CONE, load, _START), k_y=k_y, k_psi=k_psi)
    assert critical_speed(wheelset, terms=()) == pytest.approx(simple_closed_form(wheelset), rel=1e-9)
    reference = critical_speed(wheelset)

    def rate(V):
        run = run_wheelset(V, 4.0, cone_slope=CONE, axle_load=load, k_y=k_y, k_yaw=k_psi,
                           lateral_force=(500.0, 0.05), parameters=LINEAR)
        sel = run.time > 0.5
        return growth_rate(run.time[sel], run.y[sel], below=1e-3)

    lo, hi = 0.95 * reference, 1.05 * reference
    r_lo, r_hi = rate(lo), rate(hi)
    assert r_lo < 0 < r_hi  # stable 5 % below the reference's critical speed, hunting 5 % above it
    side = 0
    for _ in range(5):  # regula falsi, Illinois
        mid = lo - r_lo * (hi - lo) / (r_hi - r_lo)
        r_mid = rate(mid)
        if r_mid < 0:
            lo, r_lo = mid, r_mid
            r_hi, side = (r_hi / 2 if side == -1 else r_hi), -1
        else:
            hi, r_hi = mid, r_mid
            r_lo, side = (r_lo / 2 if side == 1 else r_lo), 1
    measured = lo - r_lo * (hi - lo) / (r_hi - r_lo)
    assert measured == pytest.approx(reference, rel=0.05)


def test_en15302_harmonic_linearisation_against_the_kinematic_wavelength():
    """EN 15302's linear regression of Delta_r weighted for a harmonic motion is the first-harmonic linearisation
    (docs/verification.md); against the UIC 519 wavelength method on the same contact search, within 5 % from 2 to
    4 mm (7 % at 5 mm, where the contact's jump to the flange root lies inside the amplitude), and at 3 mm inside the
    0.15-0.2 quoted for new S1002/UIC60 1:40 at 1435/1360 mm."""
    geo = C.default_geometry()
    ys = np.arange(-7e-3, 7e-3 + 1e-9, 0.05e-3)
    rc = C.rigid_contact(ys, geometry=geo)
    amplitudes = [2e-3, 3e-3, 4e-3, 5e-3]
    harmonic = C.equivalent_conicity(amplitudes, geo, "harmonic", rigid=rc)
    wavelength = C.equivalent_conicity(amplitudes, geo, "wavelength", rigid=rc)
    np.testing.assert_allclose(harmonic[:3], wavelength[:3], rtol=0.05)  # 5 mm: the flange root jump inside
    np.testing.assert_allclose(harmonic[3], wavelength[3], rtol=0.07)
    assert 0.15 <= harmonic[1] <= 0.2


def test_the_car_has_a_nonlinear_critical_speed_by_the_ramp_method(tmp_path):
    """railcosim stability: the car hunts after the bump at 200 km/h and stops hunting on the falling ramp; the
    speed it reports lies on the ramp, where the lateral amplitude collapses."""
    import json

    from railcosim.cli import main

    out = tmp_path / "stability"
    assert main(["stability", "scenarios/straight-80kmh.toml", "--out", str(out), "--start-kmh", "200",
                 "--end-kmh", "140", "--rate", "10", "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert (out / "stability.png").is_file()
    v = summary["critical_speed_kmh"]
    assert v is not None and 140 < v < 200
    speeds, amplitudes = (np.array(summary["windows"][k]) for k in ("speed_kmh", "amplitude_mm"))
    quiet = speeds < v - 5
    assert quiet.sum() >= 2 and np.all(amplitudes[quiet] < 0.1)  # it has stopped hunting, well before the end
    assert np.any(amplitudes[(speeds > v) & (speeds < 200)] > 0.1) and not summary["hunting_at_end"]


def test_a_wheelset_pressed_against_the_rail_meets_the_flange_wall():
    """90 kN to the left on a wheelset carrying 100 kN: the left wheel's flange takes it (two-point contact, the
    tread still loaded), the wheelset comes to rest there, and the loads still carry the axle."""
    run = run_wheelset(10.0, 1.5, lateral_force=(90e3, 1.5), k_yaw=5e6)
    v, late = run.values, run.time > 1.0
    y = run.y[late]
    assert 6.3e-3 < y.min() and y.max() < 9e-3 and np.ptp(y) < 0.05e-3  # at the flange, at rest
    assert v["wheel[1].flangeN"][late].min() > 20e3 and np.all(v["wheel[2].flangeN"][late] == 0.0)
    assert np.all(v["wheel[1].N"][late] - v["wheel[1].flangeN"][late] > 10e3)  # the tread carries load too
    assert v["wheel[1].Q"][-1] > 0 and v["wheel[2].Q"][-1] > 0
    assert v["wheel[1].Q"][-1] + v["wheel[2].Q"][-1] == pytest.approx(100e3 + MASS * 9.81, rel=0.01)
    # the mirror image to the right
    mirror = run_wheelset(10.0, 1.5, lateral_force=(-90e3, 1.5), k_yaw=5e6)
    assert mirror.y[-1] == pytest.approx(-run.y[-1], abs=1e-8)


def test_a_wheelset_that_climbs_its_flange_stops_the_run_by_name():
    """Past Nadal's limit the flange climbs; where the wheel leaves the contact table the unit stops with an error
    that names the wheelset, the time and the displacement, and never goes on with a clamped table."""
    from railcosim.fmi.units import UnitError

    with pytest.raises(UnitError, match=r"t = 0\.\d+ s: wheelset: lateral displacement from the rails 1\d\.\d\d mm "
                                        r"\(left\) and 16\.\d\d mm \(right\).*the left wheel climbs its flange"):
        run_wheelset(10.0, 1.0, lateral_force=(150e3, 1.0), k_yaw=5e6)
