"""A reference for the TrackContact unit: the linear model of a wheelset on lateral and yaw springs with profiled
wheels (Wickens 1965; Wickens, *Fundamentals of Rail Vehicle Dynamics*, 2003, ch. 2-3), its state matrix and its
linear critical speed (docs/verification.md).

The model's structure and terms are Wickens': lateral and yaw freedom, roll and heave following the rigid contact,
Kalker's linear creep law, the conicity lambda, the roll coefficient sigma, the contact-angle parameter epsilon and
the gravitational stiffness it gives, the spin creep force f23, and the gyroscopic coupling of the axle's spin. The
source text was not available here, so the expressions are written out in the unit's frame (x forward, y left,
z up, left wheel at +e0) and checked where possible: with every term off they reproduce Wickens' closed form
(``simple_closed_form``); the yaw gravitational stiffness matches the rigid contact's W d2z/dpsi2 to 0.01 %.
Kalker's spin moment (f23 xi_y, f33 omega in the yaw moment) is left out: the unit has none (Polach's spin
extension gives a lateral force only), and c33 is not in the unit's tables.

States x = (y, psi, y', psi'); Omega = V/r0; left (+) / right (-) wheel:

    xi_x  = -+ (e0 psi'/V + lambda y/r0)
    xi_y  = kappa y'/V - psi,  kappa = 1 + r0 sigma/e0         (the roll rate's share of the lateral creepage)
    omega = psi'/V                                              (a coned tread: the contact angle against the
                                                                 axle is constant)
    (m + I_x (sigma/e0)^2) y'' = -2 kappa (f22 xi_y + f23 omega) + (sigma/e0) I_wy Omega psi' - (W eps/e0) y - k_y y
    I_z psi'' = -2 f11 e0 (e0 psi'/V + lambda y/r0) - (sigma/e0) I_wy Omega y' + W delta0 (e0 - r0 delta0) psi
                - k_psi psi

with eps = e0 d2z/dy2 of the rigid contact (W eps/e0 is the lateral gravitational stiffness) and the yaw
gravitational stiffness -W delta0 (e0 - r0 delta0). Units: SI (kg, kg m2, m, N, N m, N/m, N m/rad, m/s).
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

TERMS = frozenset({"gravity_lateral", "gravity_yaw", "spin_force", "gyroscopic", "roll_creepage", "roll_inertia"})


@dataclass
class Wheelset:
    """The wheelset, its contact (linearised about the centred position) and its springs."""

    m: float          # kg
    I_x: float        # roll inertia, kg m2
    I_z: float        # yaw inertia, kg m2
    I_wy: float       # spin inertia, kg m2
    W: float          # axle load with the wheelset's weight, N
    r0: float         # rolling radius, m
    e0: float         # half the distance of the contact points, m
    delta0: float     # contact angle, rad
    lam: float        # conicity
    sigma: float      # roll coefficient (phi = sigma y / e0)
    eps: float        # contact-angle parameter (e0 d2z/dy2)
    f11: float        # Kalker's coefficients, N
    f22: float
    f23: float        # N m
    k_y: float = 0.0  # N/m
    k_psi: float = 0.0  # N m/rad


def state_matrix(w: Wheelset, V: float, terms=TERMS) -> np.ndarray:
    """The 4 x 4 state matrix at speed V (m/s) with the given terms (all of TERMS, or fewer)."""
    t = frozenset(terms)
    s = w.sigma / w.e0
    kappa = 1.0 + w.r0 * s if "roll_creepage" in t else 1.0
    f23 = w.f23 if "spin_force" in t else 0.0
    gyro = w.I_wy * (V / w.r0) * s if "gyroscopic" in t else 0.0
    k_gy = w.W * w.eps / w.e0 if "gravity_lateral" in t else 0.0
    k_gpsi = -w.W * math.tan(w.delta0) * (w.e0 - w.r0 * math.tan(w.delta0)) if "gravity_yaw" in t else 0.0
    mass = np.diag([w.m + (w.I_x * s ** 2 if "roll_inertia" in t else 0.0), w.I_z])
    damping = np.array([[2 * kappa ** 2 * w.f22 / V, 2 * kappa * f23 / V - gyro],
                        [gyro, 2 * w.f11 * w.e0 ** 2 / V]])
    stiffness = np.array([[k_gy + w.k_y, -2 * kappa * w.f22],
                          [2 * w.f11 * w.e0 * w.lam / w.r0, k_gpsi + w.k_psi]])
    inv = np.linalg.inv(mass)
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-inv @ stiffness, -inv @ damping]])


def growth(w: Wheelset, V: float, terms=TERMS) -> float:
    """The largest real part of the eigenvalues (1/s) at speed V."""
    return float(np.max(np.linalg.eigvals(state_matrix(w, V, terms)).real))


def critical_speed(w: Wheelset, terms=TERMS, v_max: float = 600.0) -> float:
    """The lowest speed (m/s) at which the largest real part crosses zero (a grid, then brentq); nan if none."""
    vs = np.geomspace(1.0, v_max, 600)
    g = np.array([growth(w, v, terms) for v in vs])
    k = np.flatnonzero((g[:-1] < 0) & (g[1:] >= 0))
    if k.size == 0:
        return float("nan")
    return brentq(lambda v: growth(w, v, terms), vs[k[0]], vs[k[0] + 1], xtol=1e-10)


def simple_closed_form(w: Wheelset) -> float:
    """Wickens' closed form for f11, f22 alone (no gravity, spin or gyroscopic terms): the Routh-Hurwitz boundary of
    (m s^2 + 2 f22 s/V + k_y)(I s^2 + 2 f11 e0^2 s/V + k_psi) + 4 f11 f22 e0 lambda/r0 = 0."""
    P = w.m * w.f11 * w.e0 ** 2 + w.I_z * w.f22
    Q = w.f22 * w.k_psi + w.f11 * w.e0 ** 2 * w.k_y
    return math.sqrt(P * Q / (w.lam * P ** 2 / (w.e0 * w.r0) - (w.m * w.k_psi - w.I_z * w.k_y) ** 2 / 4))


def coned_wheelset(lib, cone_slope: float, axle_load: float, start: dict[str, float]) -> Wheelset:
    """The unit's wheelset (its start values *start*) on a coned tread, linearised from the unit's own contact table
    and rigid contact search (|y| <= 1.5 mm), with Kalker's coefficients of its Hertz contact at the static load
    (the unit's Hertz and Kalker functions, *lib*: tests/mechanics.py)."""
    import railcosim.vehicle.contact as C
    from mechanics import Hertz
    from railcosim.vehicle.contact.unit_table import table_geometry, unit_table

    table = unit_table(0.43, cone_slope)
    i, j = np.argmin(np.abs(table["y"])), np.argmin(np.abs(table["phi"]))
    g = {k: float(table[k][0, 0, i, j]) for k in ("radius", "lever_y", "delta", "kappa_w", "kappa_r", "kappa_roll")}
    geometry = table_geometry(0.43, cone_slope)
    ys = np.linspace(0.25e-3, 1.5e-3, 6)
    rc = C.rigid_contact(ys, geometry=geometry)
    yy = np.linspace(-1.5e-3, 1.5e-3, 13)
    z_yy = 2 * np.polyfit(yy, C.rigid_contact(yy, geometry=geometry).z_w, 2)[0]
    E, nu = start["youngsModulus"], start["poissonRatio"]
    G = E / (2 * (1 + nu))
    W = axle_load + start["mass"] * 9.81
    h = Hertz()
    assert lib.hertz_contact(0.5 * g["kappa_roll"], 0.5 * (g["kappa_w"] + g["kappa_r"]), E / (1 - nu ** 2),
                             0.5 * W / math.cos(g["delta"]), ctypes.byref(h))
    c = [ctypes.c_double() for _ in range(3)]
    lib.kalker_coefficients(h.a / h.b, nu, *map(ctypes.byref, c))
    ab = h.a * h.b
    return Wheelset(m=start["mass"], I_x=start["inertia[1]"], I_z=start["inertia[3]"], I_wy=start["inertia[2]"],
                    W=W, r0=g["radius"], e0=g["lever_y"], delta0=g["delta"],
                    lam=float(np.mean(rc.delta_r / (2 * ys))), sigma=float(np.mean(g["lever_y"] * rc.phi / ys)),
                    eps=float(g["lever_y"] * z_yy), f11=G * ab * c[0].value, f22=G * ab * c[1].value,
                    f23=G * ab ** 1.5 * c[2].value)
