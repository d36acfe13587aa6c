"""Rigid contact (both wheels touching), flange contact onset and the equivalent conicity (docs/contact.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from railcosim.vehicle.contact.geometry import ContactGeometry, default_geometry
from railcosim.vehicle.contact.search import WheelContact, touch_height, wheelset_contact



@dataclass
class RigidContact:
    """Both wheels just touching, for lateral shifts y (arrays over y). z_w, phi: the wheelset's vertical position
    and roll (m, rad); delta_r = r_left - r_right (m); left, right: the contacts (penetration ~ 0)."""

    y: np.ndarray
    psi: np.ndarray
    z_w: np.ndarray
    phi: np.ndarray
    delta_r: np.ndarray
    left: WheelContact
    right: WheelContact


def rigid_contact(y, psi=0.0, geometry: ContactGeometry | None = None, phi_bracket: float = 0.05,
                  tol: float = 1e-12) -> RigidContact:
    """Solve z_w, phi so that both wheels touch (zero penetration) for each lateral shift in *y* (m).

    Touching is exact in the vertical gap (z_touch = -min vertical gap at z_w = 0, a wheel rises one for one with
    z_w), so the roll is the root of z_touch_left(phi) = z_touch_right(phi), found by the Illinois variant of
    regula falsi (bracketed, vectorised over y); then z_w = z_touch. The contacts come from the full search there.
    """
    geo = geometry or default_geometry()
    y = np.atleast_1d(np.asarray(y, dtype=float)).ravel()
    psi = np.broadcast_to(np.asarray(psi, dtype=float), y.shape).copy()

    def h(phi):
        return touch_height(y, phi, psi, "left", geo) - touch_height(y, phi, psi, "right", geo)

    # bracket: start narrow (the rigid roll is a few mrad; very large trial rolls can put a flange tip on the
    # other rail's top and make h non-monotonic) and widen where the signs do not differ yet
    half = np.full_like(y, 2e-3)
    a, b = -half, half.copy()
    fa, fb = h(a), h(b)
    while True:
        same = np.sign(fa) == np.sign(fb)
        if not np.any(same):
            break
        if np.any(half[same] * 2 > phi_bracket):
            raise ValueError(f"rigid_contact: no roll within +-{phi_bracket} rad for y = {y[same][:5]} m")
        half[same] *= 2
        a[same], b[same] = -half[same], half[same]
        fa[same], fb[same] = h(a)[same], h(b)[same]
    side = np.zeros_like(y)
    c = a.copy()
    for _ in range(100):
        c = (a * fb - b * fa) / (fb - fa)
        fc = h(c)
        left = np.sign(fc) == np.sign(fa)
        # Illinois: halve the retained end's value when the same end is kept twice, so the bracket shrinks
        a, fa, b, fb = (np.where(left, c, a), np.where(left, fc, fa), np.where(left, b, c), np.where(left, fb, fc))
        fb = np.where(left & (side == 1), fb / 2, fb)
        fa = np.where(~left & (side == -1), fa / 2, fa)
        side = np.where(left, 1, -1)
        if np.all((np.abs(b - a) < tol) | (fc == 0)):
            break
    phi = c
    z = touch_height(y, phi, psi, "left", geo)
    poses = np.stack([y, z, phi, psi], axis=1)
    L, R = wheelset_contact(poses, geo)
    return RigidContact(y, psi, z, phi, L.r - R.r, L, R)


def flange_contact_onset(geometry: ContactGeometry | None = None, y_max: float = 0.012, step: float = 0.05e-3,
                         delta_flange: float = 0.9) -> float:
    """Smallest y_w > 0 (m) at which the left wheel's rigid contact reaches the flange flank: its contact angle
    jumps above *delta_flange* (rad; 0.9 rad = 52 deg: S1002's flange root fillet reaches about 0.77 rad before
    the jump, its flank is at 1.22 rad)."""
    geo = geometry or default_geometry()
    ys = np.arange(0.0, y_max + step / 2, step)
    rc = rigid_contact(ys, geometry=geo)
    k = np.nonzero(rc.left.delta > delta_flange)[0]
    if not k.size:
        raise ValueError(f"no flange contact up to y = {y_max} m")
    if k[0] == 0:
        return 0.0
    lo, hi = ys[k[0] - 1], ys[k[0]]
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if rigid_contact([mid], geometry=geo).left.delta[0] > delta_flange:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def equivalent_conicity(amplitudes, geometry: ContactGeometry | None = None, method: str = "wavelength",
                        y_max: float = 0.012, step: float = 0.02e-3, rigid: RigidContact | None = None) -> np.ndarray:
    """Equivalent conicity for lateral amplitudes (m), from the rigid-contact Delta_r(y) on a grid of *step* up to
    the largest amplitude + 0.5 mm (at most *y_max*), or from *rigid* if given.

    - 'wavelength' (the UIC 519 definition): the cone of equal kinematic (Klingel) wavelength. The wheelset's
      kinematic motion y'' = -Delta_r(y)/(2 e0 r0) (along the track) is integrated from y = A, y' = 0 over one
      period L; then lambda_eq = e0 r0 (2 pi / L)^2, which does not depend on e0 r0.
    - 'harmonic': first-harmonic balance, lambda_eq = b1 / (2 A), b1 the sine coefficient of Delta_r(A sin t).
    """
    geo = geometry or default_geometry()
    if rigid is None:
        # Delta_r is needed up to the amplitude only (the kinematic motion stays within +-A)
        top = min(y_max, float(np.max(np.abs(amplitudes))) + 0.5e-3)
        ys = np.arange(-top, top + step / 2, step)
        rigid = rigid_contact(ys, geometry=geo)
    ys, dr = rigid.y, rigid.delta_r
    out = []
    for A in np.atleast_1d(np.asarray(amplitudes, dtype=float)):
        if not 0 < A <= ys.max():
            raise ValueError(f"amplitude {A} m outside the tabulated Delta_r (up to {ys.max()} m)")
        if method == "harmonic":
            t = np.linspace(0, 2 * np.pi, 4001)[:-1]
            b1 = 2 * np.mean(np.interp(A * np.sin(t), ys, dr) * np.sin(t))
            out.append(b1 / (2 * A))
        elif method == "wavelength":
            k = 1.0  # e0 r0 scaled out: y'' = -Delta_r(y)/2 with x in units of sqrt(e0 r0)

            def rhs(_x, s):
                return [s[1], -np.interp(s[0], ys, dr) / (2 * k)]

            def turn(_x, s):
                return s[1]

            turn.direction = 1.0  # y' from - to +: the far turning point (after half a period)
            lin = max(abs(np.interp(A, ys, dr)) / (2 * A), 1e-6)
            x_end = 20 * 2 * np.pi / math.sqrt(lin)
            sol = solve_ivp(rhs, (0, x_end), [A, 0.0], events=turn, rtol=1e-10, atol=1e-14, max_step=x_end / 2000)
            if not sol.t_events[0].size:
                raise ValueError(f"no kinematic oscillation at amplitude {A} m")
            half = sol.t_events[0][0]
            out.append(k * (2 * np.pi / (2 * half)) ** 2)
        else:
            raise ValueError(f"method must be 'wavelength' or 'harmonic', got {method!r}")
    return np.array(out)


