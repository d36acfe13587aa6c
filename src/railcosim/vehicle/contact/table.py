"""A lookup table of the contact search over the wheelset's pose, and the comparison of two contact results."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from railcosim.vehicle.contact.geometry import ContactGeometry, SIDES, default_geometry
from railcosim.vehicle.contact.search import WheelContact, _as_poses, _search_left, touch_height


TABLE_QUANTITIES = ("s_w", "s_r", "delta", "r", "kappa_w", "kappa_r", "kappa_w_roll", "x", "z_touch")
"""What a `ContactTable` holds per wheel and node (units as in `WheelContact`)."""


def _symmetric(axis: np.ndarray) -> bool:
    return bool(np.allclose(axis, -axis[::-1], rtol=0, atol=1e-15))


def _locate(axis: np.ndarray, q: np.ndarray):
    """Cell index and fraction on a uniform axis; clamped to the axis. Fractions within 1e-9 of a node snap to it,
    so that a query on a node returns the node's value exactly."""
    n = axis.size
    if n == 1:
        return np.zeros(q.shape, dtype=int), np.zeros(q.shape)
    h = (axis[-1] - axis[0]) / (n - 1)
    f = (q - axis[0]) / h
    fr = np.rint(f)
    f = np.clip(np.where(np.abs(f - fr) < 1e-9, fr, f), 0, n - 1)
    i = np.minimum(np.floor(f).astype(int), n - 2)
    return i, f - i


@dataclass
class ContactTable:
    """Contact geometry at incipient contact over a regular grid of (y_w, phi, |psi|), for both wheels.

    Axes (m, rad, rad), uniform and ascending: ``y`` lateral shift, ``phi`` roll, ``psi`` the magnitude of yaw
    (starting at 0): a single wheel's geometry is even in yaw (the mirror image front to back), only ``x`` (the
    contact ahead of the axle) is odd and takes the sign of psi. ``values[name]`` is a float64 array of shape
    (2, len(y), len(phi), len(psi)), index 0 the left wheel, 1 the right one, for the names in TABLE_QUANTITIES.

    The vertical position is not an axis: for each wheel a node holds ``z_touch``, the z_w at which that wheel just
    touches, and the contact found there. The vertical gap shifts one for one with z_w and the contact point does
    not move to first order, so the lookup gives penetration = (z_touch - z_w) cos(delta) and the stored contact;
    the error of this is second order in the penetration (see docs/contact.md for its size).
    """

    y: np.ndarray
    phi: np.ndarray
    psi: np.ndarray
    values: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def build(cls, geometry: ContactGeometry | None = None, y=None, phi=None, psi=None) -> "ContactTable":
        """Run the contact search at every node (defaults: y +-8 mm by 0.1 mm, phi +-10 mrad by 0.5 mrad,
        |psi| 0..10 mrad by 2.5 mrad)."""
        geo = geometry or default_geometry()
        y = np.linspace(-8e-3, 8e-3, 161) if y is None else np.asarray(y, dtype=float)
        phi = np.linspace(-10e-3, 10e-3, 41) if phi is None else np.asarray(phi, dtype=float)
        psi = np.linspace(0.0, 10e-3, 5) if psi is None else np.asarray(psi, dtype=float)
        for name, ax in (("y", y), ("phi", phi), ("psi", psi)):
            if ax.ndim != 1 or ax.size < 1 or (ax.size > 1 and not np.allclose(np.diff(ax), np.diff(ax)[0],
                                                                                rtol=1e-9, atol=0)):
                raise ValueError(f"ContactTable: axis {name} must be 1-D, uniform and ascending")
            if ax.size > 1 and np.diff(ax)[0] <= 0:
                raise ValueError(f"ContactTable: axis {name} must be ascending")
        if psi[0] != 0.0:
            raise ValueError("ContactTable: the psi axis is |psi| and must start at 0")
        t0 = time.perf_counter()
        Y, F, S = np.meshgrid(y, phi, psi, indexing="ij")
        shape = Y.shape
        values = {k: np.empty((2,) + shape) for k in TABLE_QUANTITIES}

        def nodes(sign_y_phi: float, side_index: int, side: str) -> None:
            yy, ff, ss = (sign_y_phi * Y).ravel(), (sign_y_phi * F).ravel(), S.ravel()
            zt = touch_height(yy, ff, ss, "left", geo)
            out = _search_left(geo, yy, zt, ff, ss)
            for k in TABLE_QUANTITIES:
                v = out[k].reshape(shape)
                values[k][side_index] = -v if (k == "x" and side == "right") else v

        nodes(1.0, 0, "left")
        # right wheel at (y, phi, psi) = mirror image of the left one at (-y, -phi, -psi); even in psi, x odd
        if _symmetric(y) and _symmetric(phi):
            for k in TABLE_QUANTITIES:
                v = values[k][0][::-1, ::-1, :]
                values[k][1] = -v if k == "x" else v
        else:
            nodes(-1.0, 1, "right")
        meta = {
            "gauge": geo.track.gauge,
            "gauge_depth": geo.track.gauge_depth,
            "rail_inclination": geo.track.rail_inclination,
            "back_to_back": geo.wheelset.back_to_back,
            "nominal_radius": geo.wheelset.nominal_radius,
            "wheel": geo.wheel.name,
            "rail": geo.rail.name,
            "build_seconds": time.perf_counter() - t0,
        }
        return cls(y, phi, psi, values, meta)

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.y.size, self.phi.size, self.psi.size)

    def lookup(self, pose) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """(left, right) dicts of arrays for poses (y_w, z_w, phi, psi) or an (N, 4) array: the TABLE_QUANTITIES
        trilinearly interpolated, plus ``penetration`` (m), ``inside`` (the pose is within the axes; outside,
        the values are those at the nearest face) and ``cell_spread`` (max - min of s_w over the cell's corners,
        m: large where the cell holds a contact jump)."""
        poses, _ = _as_poses(pose)
        y, z, phi, psi = poses.T
        apsi = np.abs(psi)
        (i, ty), (j, tf), (k, ts) = _locate(self.y, y), _locate(self.phi, phi), _locate(self.psi, apsi)
        ny, nf, ns = self.shape
        i1, j1, k1 = np.minimum(i + 1, ny - 1), np.minimum(j + 1, nf - 1), np.minimum(k + 1, ns - 1)
        corners = [(ii, jj, kk, wy * wf * ws)
                   for ii, wy in ((i, 1 - ty), (i1, ty))
                   for jj, wf in ((j, 1 - tf), (j1, tf))
                   for kk, ws in ((k, 1 - ts), (k1, ts))]
        inside = ((y >= self.y[0]) & (y <= self.y[-1]) & (phi >= self.phi[0]) & (phi <= self.phi[-1])
                  & (apsi <= self.psi[-1]))
        sides = []
        for s in range(2):
            out: dict[str, np.ndarray] = {}
            for name in TABLE_QUANTITIES:
                arr = self.values[name][s]
                out[name] = sum(w * arr[ii, jj, kk] for ii, jj, kk, w in corners)
            out["x"] = out["x"] * np.sign(psi)
            # spread of s_w over the cell's corners: above a millimetre or so the cell holds a contact jump and
            # the interpolated contact lies between two branches (a C unit may want to fall back to the search)
            sw = self.values["s_w"][s]
            corner_sw = np.stack([sw[ii, jj, kk] for ii, jj, kk, _ in corners])
            out["cell_spread"] = corner_sw.max(axis=0) - corner_sw.min(axis=0)
            out["penetration"] = (out["z_touch"] - z) * np.cos(out["delta"])
            out["inside"] = inside
            sides.append(out)
        return sides[0], sides[1]

    def save_npz(self, path: str | Path) -> Path:
        """Plain float64 arrays: y_axis, phi_axis, psi_axis, one (2, ny, nphi, npsi) array per quantity, and
        ``meta_json`` (a string) with the geometry the table was built for."""
        import io
        import json

        from railcosim.common.results import atomic_write

        buf = io.BytesIO()
        arrays = {f"{k}": np.ascontiguousarray(v, dtype=np.float64) for k, v in self.values.items()}
        np.savez(buf, y_axis=self.y, phi_axis=self.phi, psi_axis=self.psi,
                 quantities=np.array(list(self.values)), sides=np.array(SIDES),
                 meta_json=np.array(json.dumps(self.meta)), **arrays)
        return atomic_write(path, buf.getvalue())

    @classmethod
    def load_npz(cls, path: str | Path) -> "ContactTable":
        import json

        with np.load(path, allow_pickle=False) as f:
            names = [str(n) for n in f["quantities"]]
            values = {n: np.array(f[n]) for n in names}
            return cls(np.array(f["y_axis"]), np.array(f["phi_axis"]), np.array(f["psi_axis"]), values,
                       json.loads(str(f["meta_json"])))


def compare(reference: dict[str, np.ndarray] | WheelContact, other: dict[str, np.ndarray],
            names=("s_w", "s_r", "penetration", "delta", "r")) -> dict[str, dict[str, float]]:
    """Max and rms of (other - reference) per quantity (in the quantities' own units)."""
    ref = reference.as_dict() if isinstance(reference, WheelContact) else reference
    out = {}
    for n in names:
        e = np.asarray(other[n], dtype=float) - np.asarray(ref[n], dtype=float)
        out[n] = {"max": float(np.max(np.abs(e))), "rms": float(np.sqrt(np.mean(e**2))),
                  "p99": float(np.percentile(np.abs(e), 99))}
    return out


