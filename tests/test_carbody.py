"""The Carbody unit: a rigid body under the forces at its two interface points."""

from __future__ import annotations

import pytest

from railcosim.fmi.units import Unit

M, IYY, A, ZI, G = 33142.0, 687231.0, 9.5, -0.8, 9.81


def run(fmu, inputs: dict, seconds: float, h: float = 1e-3) -> dict:
    with Unit.open(fmu) as u:
        u.initialize(inputs=inputs)
        for _ in range(round(seconds / h)):
            u.step(h)
        names = [v.name for v in u.model_description.modelVariables if v.causality == "output"]
        return u.get(names)


def test_weight_carried_at_both_interfaces_keeps_it_at_rest(carbody_fmu):
    out = run(carbody_fmu, {"front.f[3]": M * G / 2, "rear.f[3]": M * G / 2}, 1.0)
    for k in range(1, 4):
        assert abs(out[f"r[{k}]"]) < 1e-12 and abs(out[f"phi[{k}]"]) < 1e-15


def test_free_fall(carbody_fmu):
    out = run(carbody_fmu, {}, 0.5)
    assert out["r[3]"] == pytest.approx(-G * 0.5 ** 2 / 2, rel=1e-9)
    assert out["sensor[2].a[3]"] == pytest.approx(-G, rel=1e-12)


def test_force_at_the_front_lifts_and_pitches_nose_up(carbody_fmu):
    F = 1000.0
    out = run(carbody_fmu, {"front.f[3]": M * G / 2 + F, "rear.f[3]": M * G / 2}, 0.2)
    # z: F/m; pitch about +y (x forward, z up): p x F has M_y = -a F, so the nose goes up (negative pitch)
    assert out["v[3]"] == pytest.approx(F / M * 0.2, rel=1e-9)
    assert out["w[2]"] == pytest.approx(-A * F / IYY * 0.2, rel=1e-9)
    assert out["sensor[1].a[3]"] == pytest.approx(F / M + A ** 2 * F / IYY, rel=1e-9)
    assert out["sensor[3].a[3]"] == pytest.approx(F / M - A ** 2 * F / IYY, rel=1e-9)
    # the front interface point rises by the translation plus the pitch lever
    assert out["front.r[3]"] == pytest.approx(out["r[3]"] - out["phi[2]"] * A, rel=1e-9)


def test_lateral_force_below_the_centre_of_gravity_rolls_the_body(carbody_fmu):
    F = 500.0
    out = run(carbody_fmu, {"front.f[3]": M * G / 2, "rear.f[3]": M * G / 2, "front.f[2]": F, "rear.f[2]": F}, 0.1)
    # M_x = p_y F_z - p_z F_y = -z_i F (z_i < 0): a lateral push below the centre of gravity rolls it positive
    assert out["w[1]"] == pytest.approx(-ZI * 2 * F / 30000.0 * 0.1, rel=1e-9)
    assert out["v[2]"] == pytest.approx(2 * F / M * 0.1, rel=1e-9)
