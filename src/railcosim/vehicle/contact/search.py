"""The contact search of a rigid wheelset on straight track: the point of the wheel surface nearest the rail
(docs/contact.md)."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from railcosim.vehicle.profiles import Profile
from railcosim.vehicle.contact.geometry import ContactGeometry, default_geometry



def _rot(cf, sf, cp, sp, vx, vy, vz):
    """R = Rz(psi) Rx(phi) applied to a wheelset-frame vector: track (X, Y, Z)."""
    ry = cf * vy - sf * vz
    return cp * vx - sp * ry, sp * vx + cp * ry, sf * vy + cf * vz


class _Pose:
    """Broadcastable pose arrays and their trig values; shape (N, 1) so that profile points run along axis 1."""

    def __init__(self, y, z, phi, psi):
        self.y, self.z, self.phi, self.psi = (np.asarray(a, dtype=float).reshape(-1, 1) for a in (y, z, phi, psi))
        self.cf, self.sf = np.cos(self.phi), np.sin(self.phi)
        self.cp, self.sp = np.cos(self.psi), np.sin(self.psi)


def _vertical_gap(geo: ContactGeometry, P: _Pose, u, theta_iterations: int = 1, r=None):
    """Vertical gap (m) between the left wheel's profile circles at coordinates *u* and the rail below them, each
    minimised over the circumferential angle theta by Newton steps from theta = 0 (theta = 0 is exact at psi = 0;
    one step leaves an error in the gap of order r theta^4, under 0.1 um at psi = 10 mrad). Returns (gap, theta);
    gap is +inf where the circle's lowest point is not above the rail profile."""
    rail = geo.rail
    r = geo.radius(u) if r is None else r
    yw = geo.e_w + u
    # track Y, Z of the circle point at theta = 0, written out (this is the hot loop of the search)
    a = P.cf * yw
    Y0 = P.y - geo.e_r + P.cp * a
    Zc = geo.wheelset.nominal_radius - geo.z_top + P.z + P.sf * yw
    sfr = P.sf * r
    cfr = P.cf * r
    if theta_iterations and np.any(P.psi != 0.0):
        theta = np.zeros(np.broadcast_shapes(np.shape(u), P.y.shape))
        spr = P.sp * r
        cpsfr = P.cp * sfr
        for _ in range(theta_iterations):
            st, ct = np.sin(theta), np.cos(theta)
            yr = Y0 + spr * st + cpsfr * ct
            _, d1, d2 = rail.eval3(yr)
            dY = spr * ct - cpsfr * st
            g1 = cfr * st + d1 * dY
            g2 = cfr * ct + d2 * dY**2 - d1 * (spr * st + cpsfr * ct)
            theta = np.clip(theta - g1 / np.where(np.abs(g2) > 1e-9, g2, 1e-9), -0.3, 0.3)
        st, ct = np.sin(theta), np.cos(theta)
        yr = Y0 + spr * st + cpsfr * ct
        gap = Zc - cfr * ct + rail.z_at(yr)
    else:
        theta = np.zeros(np.broadcast_shapes(np.shape(u), P.y.shape))
        yr = Y0 + P.cp * sfr
        gap = Zc - cfr + rail.z_at(yr)
    outside = (yr < rail.y_min) | (yr > rail.y_max)
    gap[outside] = np.inf
    return gap, theta


def _min_vertical_gap(geo: ContactGeometry, P: _Pose, chunk: int = 4000):
    """Minimum vertical gap over the wheel surface: (gap, u, theta) arrays of shape (N,)."""
    n = P.y.shape[0]
    gap_out, u_out, th_out = np.empty(n), np.empty(n), np.empty(n)
    U = geo.u_grid[None, :]
    r_grid = geo.radius(U)
    k = int(round(geo.coarse_step / geo.fine_step))
    fine = np.arange(-k, k + 1) * geo.fine_step
    for a in range(0, n, chunk):
        sl = slice(a, min(n, a + chunk))
        Pc = _Pose(P.y[sl], P.z[sl], P.phi[sl], P.psi[sl])
        g, _ = _vertical_gap(geo, Pc, U, r=r_grid)
        # local minima of the coarse gap (inclusive of the ends); keep the best two so that a near tie between
        # tread and flange is settled on the fine grid, not by the coarse one
        gp = np.pad(g, ((0, 0), (1, 1)), constant_values=np.inf)
        is_min = (g <= gp[:, :-2]) & (g <= gp[:, 2:]) & np.isfinite(g)
        score = np.where(is_min, g, np.inf)
        best = np.argsort(score, axis=1)[:, :2]
        cand_u = geo.u_grid[best]  # (m, 2)
        uf = (cand_u[:, :, None] + fine[None, None, :]).reshape(cand_u.shape[0], -1)
        uf = np.clip(uf, geo.u_lo, geo.u_hi)
        gf, thf = _vertical_gap(geo, Pc, uf, theta_iterations=2)
        j = np.argmin(gf, axis=1)
        rows = np.arange(uf.shape[0])
        # parabola through the best fine point and its neighbours (inside the same candidate's window)
        jl = np.clip(j - 1, 0, uf.shape[1] - 1)
        jr = np.clip(j + 1, 0, uf.shape[1] - 1)
        g0, gl, gr = gf[rows, j], gf[rows, jl], gf[rows, jr]
        with np.errstate(invalid="ignore"):  # inf - inf where a candidate's window is off the rail
            den = gl - 2 * g0 + gr
        same = (jl // (2 * k + 1) == j // (2 * k + 1)) & (jr // (2 * k + 1) == j // (2 * k + 1))
        ok = same & np.isfinite(den) & (den > 0) & (jl != j) & (jr != j)
        with np.errstate(invalid="ignore"):
            shift = np.where(ok, 0.5 * (gl - gr) / np.where(ok, den, 1.0), 0.0)
        u_best = np.clip(uf[rows, j] + np.clip(shift, -1, 1) * geo.fine_step, geo.u_lo, geo.u_hi)
        Pc_u = u_best[:, None]
        gb, thb = _vertical_gap(geo, Pc, Pc_u, theta_iterations=3)
        better = gb[:, 0] <= g0
        gap_out[sl] = np.where(better, gb[:, 0], g0)
        u_out[sl] = np.where(better, u_best, uf[rows, j])
        th_out[sl] = np.where(better, thb[:, 0], thf[rows, j])
    return gap_out, u_out, th_out


def _wheel_terms(geo: ContactGeometry, Pf: _Pose, u, th):
    """Left wheel point (u, theta) in the left rail's profile frame and its derivatives. Pf holds (N,) arrays.
    Returns X (ahead of the wheel circle's centre), p_y, p_z and the 2-vectors (y_p, z_p components) of
    dp/du, dp/dtheta, d2p/du2, d2p/du dtheta, d2p/dtheta2."""
    wheel, r0 = geo.wheel, geo.wheelset.nominal_radius
    cf, sf, cp, sp = Pf.cf[:, 0], Pf.sf[:, 0], Pf.cp[:, 0], Pf.sp[:, 0]
    zw, r1, r2 = wheel.eval3(u)
    r = r0 + zw - geo.z_rc
    st, ct = np.sin(th), np.cos(th)
    yw = geo.e_w + u
    X, Y, Z = _rot(cf, sf, cp, sp, r * st, yw, -r * ct)
    # X relative to the centre of the wheel circle: how far the point is ahead of the axle
    X = X - _rot(cf, sf, cp, sp, 0.0, yw, 0.0)[0]
    # derivatives in track components; rail-profile components are (Y, -Z)
    _, au_y, au_z = _rot(cf, sf, cp, sp, r1 * st, 1.0, -r1 * ct)
    _, at_y, at_z = _rot(cf, sf, cp, sp, r * ct, 0.0, r * st)
    _, auu_y, auu_z = _rot(cf, sf, cp, sp, r2 * st, 0.0, -r2 * ct)
    _, aut_y, aut_z = _rot(cf, sf, cp, sp, r1 * ct, 0.0, r1 * st)
    _, att_y, att_z = _rot(cf, sf, cp, sp, -r * st, 0.0, r * ct)
    p_y = Pf.y[:, 0] + Y - geo.e_r
    p_z = geo.z_top - (r0 + Pf.z[:, 0] + Z)
    return (X, p_y, p_z, (au_y, -au_z), (at_y, -at_z), (auu_y, -auu_z), (aut_y, -aut_z), (att_y, -att_z))


def _rail_distance(rail: Profile, py, pz, iterations: int = 6):
    """Signed distance (m, > 0 outside the rail) from points (py, pz) of the rail's profile frame to the rail
    curve, by a safeguarded Newton iteration for the foot point from the point straight below; (d, v)."""
    v = np.clip(py, rail.y_min, rail.y_max)
    for _ in range(iterations):
        zr, z1, z2 = rail.eval3(v)
        f = (py - v) + (pz - zr) * z1
        fp = -1 - z1**2 + (pz - zr) * z2
        # keep the Newton step a descent step of the squared distance (f' < 0), and short
        fp = np.minimum(fp, -0.1 * (1 + z1**2))
        v = np.clip(v - np.clip(f / fp, -0.5e-3, 0.5e-3), rail.y_min, rail.y_max)
    zr, z1 = rail.z_at(v), rail.dz_dy(v)
    return ((py - v) * z1 - (pz - zr)) / np.sqrt(1 + z1**2), v


def _polish(geo: ContactGeometry, Pf: _Pose, u, th, v, iterations: int = 12, max_step: float = 1e-3):
    """Newton on the common-normal conditions for (u, theta, v): the foot point condition (p - Q(v)).t = 0 and
    the wheel's two tangents normal to the rail normal. Returns (u, theta, v, converged)."""
    rail = geo.rail
    n = u.size
    u, th, v = u.copy(), th.copy(), v.copy()
    converged = np.zeros(n, dtype=bool)
    active = np.ones(n, dtype=bool)
    for _ in range(iterations):
        X, p_y, p_z, a, b, auu, aut, att = _wheel_terms(geo, Pf, u, th)
        zr, z1, z2 = rail.eval3(v)
        F = np.stack([(p_y - v) + (p_z - zr) * z1, a[0] * z1 - a[1], b[0] * z1 - b[1]], axis=1)
        J = np.empty((n, 3, 3))
        J[:, 0, 0] = a[0] + a[1] * z1
        J[:, 0, 1] = b[0] + b[1] * z1
        J[:, 0, 2] = -1 - z1**2 + (p_z - zr) * z2
        J[:, 1, 0] = auu[0] * z1 - auu[1]
        J[:, 1, 1] = aut[0] * z1 - aut[1]
        J[:, 1, 2] = a[0] * z2
        J[:, 2, 0] = aut[0] * z1 - aut[1]
        J[:, 2, 1] = att[0] * z1 - att[1]
        J[:, 2, 2] = b[0] * z2
        det = np.linalg.det(J)
        good = active & np.isfinite(det) & (np.abs(det) > 1e-300) & np.all(np.isfinite(F), axis=1)
        step = np.zeros((n, 3))
        if np.any(good):
            step[good] = np.linalg.solve(J[good], -F[good][:, :, None])[:, :, 0]
        step[:, 0] = np.clip(step[:, 0], -max_step, max_step)
        step[:, 1] = np.clip(step[:, 1], -0.02, 0.02)
        step[:, 2] = np.clip(step[:, 2], -max_step, max_step)
        u, th, v = u + step[:, 0], th + step[:, 1], v + step[:, 2]
        small = (np.abs(step[:, 0]) < 1e-11) & (np.abs(step[:, 2]) < 1e-11) & (np.abs(step[:, 1]) < 1e-9)
        converged |= good & small
        active &= ~converged
        if not np.any(active):
            break
    return u, th, v, converged


def _search_left(geo: ContactGeometry, y, z, phi, psi, near_gap: float = 20e-6) -> dict[str, np.ndarray]:
    """The contact search for the left wheel, vectorised over poses (arrays of equal length)."""
    P = _Pose(y, z, phi, psi)
    wheel, rail = geo.wheel, geo.rail
    gap_v, u_v, th_v = _min_vertical_gap(geo, P)
    n = gap_v.size

    r0 = geo.wheelset.nominal_radius

    def distance(idx, uu, tt):
        cf, sf, cp, sp = P.cf[idx, 0], P.sf[idx, 0], P.cp[idx, 0], P.sp[idx, 0]
        r = geo.radius(uu)
        _, Y, Z = _rot(cf, sf, cp, sp, r * np.sin(tt), geo.e_w + uu, -r * np.cos(tt))
        return _rail_distance(rail, P.y[idx, 0] + Y - geo.e_r, geo.z_top - (r0 + P.z[idx, 0] + Z))

    def accept(idx, u0, t0, d_ref, tol_u):
        """Polish from (u0, t0); keep the result where it converged near the start and is not worse."""
        Pi = _Pose(P.y[idx, 0], P.z[idx, 0], P.phi[idx, 0], P.psi[idx, 0])
        _, py0, _, *_ = _wheel_terms(geo, Pi, u0, t0)
        uu, tt, vv, conv = _polish(geo, Pi, u0, t0, py0)
        _, py, pz, *_ = _wheel_terms(geo, Pi, uu, tt)
        zr, z1 = rail.z_at(vv), rail.dz_dy(vv)
        dd = ((py - vv) * z1 - (pz - zr)) / np.sqrt(1 + z1**2)
        ok = (conv & (uu >= geo.u_lo) & (uu <= geo.u_hi) & (vv >= rail.y_min) & (vv <= rail.y_max)
              & (np.abs(uu - u0) < tol_u) & np.isfinite(dd) & (dd <= d_ref + 1e-9))
        return uu, tt, vv, dd, ok

    u, th = u_v.copy(), th_v.copy()
    all_idx = np.arange(n)
    d_start, v = distance(all_idx, u_v, th_v)
    d = d_start.copy()
    # Near contact (|vertical gap| < near_gap) the normal-distance minimum is the vertical-gap one moved by about
    # gap * tan(delta): polish from there. Elsewhere the two can rank the candidate points differently (a lifted
    # wheel, or deep overlap where flange root and gauge corner are nearly conformal and the normal distance is
    # flat over several mm): search the normal distance itself over the whole wheel.
    near = np.abs(gap_v) < near_gap
    ok = np.zeros(n, dtype=bool)
    idx = all_idx[near]
    if idx.size:
        uu, tt, vv, dd, good = accept(idx, u_v[idx], th_v[idx], d_start[idx], np.inf)
        sel = idx[good]
        u[sel], th[sel], v[sel], d[sel] = uu[good], tt[good], vv[good], dd[good]
        ok[sel] = True
    bad = all_idx[~ok]
    if bad.size:
        Pb = _Pose(P.y[bad, 0], P.z[bad, 0], P.phi[bad, 0], P.psi[bad, 0])
        rows = np.arange(bad.size)
        # coarse grid, the best two local minima, a fine grid around each
        gv, tg = _vertical_gap(geo, Pb, geo.u_grid[None, :], theta_iterations=1)
        ug = np.broadcast_to(geo.u_grid[None, :], gv.shape)
        dg, _ = distance(np.repeat(bad, gv.shape[1]), ug.ravel(), tg.ravel())
        dg = np.where(np.isfinite(gv), dg.reshape(gv.shape), np.inf)
        dp = np.pad(dg, ((0, 0), (1, 1)), constant_values=np.inf)
        score = np.where((dg <= dp[:, :-2]) & (dg <= dp[:, 2:]) & np.isfinite(dg), dg, np.inf)
        best = np.argsort(score, axis=1)[:, :2]
        k = int(round(geo.coarse_step / geo.fine_step))
        fine = np.arange(-k, k + 1) * geo.fine_step
        uf = np.clip((geo.u_grid[best][:, :, None] + fine).reshape(bad.size, -1), geo.u_lo, geo.u_hi)
        gf, tf = _vertical_gap(geo, Pb, uf, theta_iterations=2)
        df, _ = distance(np.repeat(bad, uf.shape[1]), uf.ravel(), tf.ravel())
        df = np.where(np.isfinite(gf), df.reshape(gf.shape), np.inf)
        j = np.argmin(df, axis=1)
        better = df[rows, j] < d[bad]
        sel = bad[better]
        u[sel], th[sel], d[sel] = uf[rows, j][better], tf[rows, j][better], df[rows, j][better]
        _, v[bad] = distance(bad, u[bad], th[bad])
        uu, tt, vv, dd, good = accept(bad, u[bad], th[bad], d[bad], 2 * geo.coarse_step)
        sel = bad[good]
        u[sel], th[sel], v[sel], d[sel] = uu[good], tt[good], vv[good], dd[good]
        ok[sel] = True
    Pf = _Pose(P.y[:, 0], P.z[:, 0], P.phi[:, 0], P.psi[:, 0])
    X, p_y, p_z, *_ = _wheel_terms(geo, Pf, u, th)
    z1 = rail.dz_dy(v)
    w1 = wheel.dz_dy(u)
    r = geo.radius(u)
    # no wheel point above the rail profile at all (wheelset off the rail): nothing to report
    off = ~np.isfinite(gap_v)
    if np.any(off):
        for a in (u, v, d, z1, r, X, p_y, p_z, th, w1):
            a[off] = np.nan
        ok[off] = False
    return {
        "s_w": u,
        "s_r": v,
        "penetration": -d,
        "delta": -np.arctan(z1),
        "r": r,
        "kappa_w": wheel.curvature(u),
        "kappa_r": rail.curvature(v),
        "kappa_w_roll": 1.0 / (r * np.sqrt(1.0 + w1**2)),
        "x": X,
        "y": p_y + geo.e_r,
        "z": geo.z_top - p_z,
        "theta": th,
        "gap_vertical": gap_v,
        "z_touch": P.z[:, 0] - gap_v,
        "converged": ok,
    }


@dataclass
class WheelContact:
    """One wheel's contact (floats for one pose, arrays for many). Lengths m, angles rad, curvatures 1/m.

    s_w, s_r: lateral profile coordinates y_p of the contact point on wheel and rail (paper: s_1^w, s_2^r);
    penetration: normal approach, > 0 in contact; delta: contact angle from the track vertical, > 0 leaning towards
    the track centre; r: rolling radius; kappa_w, kappa_r: lateral curvatures (convex > 0); kappa_w_roll: the
    wheel's curvature in the rolling direction, cos(delta_w)/r; x, y, z: the contact point (on the wheel) in the
    track frame; theta: its angle on the wheel's circumference from the lowest point (x ~ r theta); gap_vertical:
    the smallest vertical gap (m, < 0 overlapping); z_touch: the z_w at which this wheel would just touch with the
    same y_w, phi, psi; converged: the common-normal Newton step converged (else the vertical-gap point).
    """

    side: str
    s_w: Any
    s_r: Any
    penetration: Any
    delta: Any
    r: Any
    kappa_w: Any
    kappa_r: Any
    kappa_w_roll: Any
    x: Any
    y: Any
    z: Any
    theta: Any
    gap_vertical: Any
    z_touch: Any
    converged: Any

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def _as_poses(pose) -> tuple[np.ndarray, bool]:
    a = np.asarray(pose, dtype=float)
    single = a.ndim == 1
    a = np.atleast_2d(a)
    if a.shape[-1] != 4:
        raise ValueError(f"a wheelset pose is (y_w, z_w, phi, psi); got shape {np.shape(pose)}")
    return a, single


def _search(geo: ContactGeometry, poses: np.ndarray, side: str) -> dict[str, np.ndarray]:
    y, z, phi, psi = poses.T
    if side == "left":
        return _search_left(geo, y, z, phi, psi)
    if side == "right":
        # mirror image in y: the right pair under (y, z, phi, psi) is the left pair under (-y, z, -phi, -psi)
        out = _search_left(geo, -y, z, -phi, -psi)
        out["y"] = -out["y"]
        return out
    raise ValueError(f"side must be 'left' or 'right', got {side!r}")


def _wrap(side: str, out: dict[str, np.ndarray], single: bool) -> WheelContact:
    if single:
        vals = {k: (bool(v[0]) if k == "converged" else float(v[0])) for k, v in out.items()}
    else:
        vals = out
    return WheelContact(side=side, **vals)


def contact_point(pose, side: str = "left", geometry: ContactGeometry | None = None) -> WheelContact:
    """Contact of one wheel for a wheelset pose (y_w, z_w, phi, psi) or an (N, 4) array of poses."""
    geo = geometry or default_geometry()
    poses, single = _as_poses(pose)
    return _wrap(side, _search(geo, poses, side), single)


def wheelset_contact(pose, geometry: ContactGeometry | None = None) -> tuple[WheelContact, WheelContact]:
    """(left, right) contacts for a wheelset pose or an (N, 4) array of poses."""
    return contact_point(pose, "left", geometry), contact_point(pose, "right", geometry)


def touch_height(y, phi, psi=0.0, side: str = "left", geometry: ContactGeometry | None = None) -> np.ndarray:
    """z_w (m) at which a wheel just touches its rail for the given y_w, phi, psi (arrays broadcast)."""
    geo = geometry or default_geometry()
    y, phi, psi = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (y, phi, psi)))
    shape = y.shape
    y, phi, psi = y.ravel(), phi.ravel(), psi.ravel()
    if side == "right":
        y, phi, psi = -y, -phi, -psi
    elif side != "left":
        raise ValueError(f"side must be 'left' or 'right', got {side!r}")
    gap, _, _ = _min_vertical_gap(geo, _Pose(y, np.zeros_like(y), phi, psi))
    return (-gap).reshape(shape)


