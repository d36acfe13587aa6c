"""The numbers docs/contact.md quotes: placement, conicity, flange contact, yaw, the table's and the nets' errors,
and the rates."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from railcosim.vehicle.contact.geometry import ContactGeometry, default_geometry, estimate_rail_inclination
from railcosim.vehicle.contact.net import _err_stats, build_net, net_forward, save_net_npz
from railcosim.vehicle.contact.poses import contact_poses, random_poses
from railcosim.vehicle.contact.rigid import equivalent_conicity, flange_contact_onset, rigid_contact
from railcosim.vehicle.contact.search import wheelset_contact
from railcosim.vehicle.contact.table import ContactTable



def _rate(fn, n_calls: int) -> float:
    """Calls per second of fn() (best of 3 batches)."""
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n_calls):
            fn()
        best = min(best, (time.perf_counter() - t0) / n_calls)
    return 1.0 / best



def report(n_test: int = 2000, geometry: ContactGeometry | None = None, table: ContactTable | None = None,
           out_dir: str | Path | None = None) -> dict[str, Any]:
    """Everything docs/contact.md quotes: placement, conicity, flange contact, yaw effect, the table's and the
    nets' errors against the search on independent poses, and evaluation rates. Seeded; about 2 minutes."""
    geo = geometry or default_geometry()
    out: dict[str, Any] = {"geometry": geo.describe(),
                           "rail_inclination_estimate": estimate_rail_inclination(geo.rail)}
    ys = np.arange(-12e-3, 12e-3 + 1e-9, 0.02e-3)
    rc = rigid_contact(ys, geometry=geo)
    amps = np.array([1, 2, 3, 4, 5, 6]) * 1e-3
    out["conicity"] = {"amplitude_mm": (amps * 1e3).tolist(),
                       "wavelength": equivalent_conicity(amps, geo, "wavelength", rigid=rc).tolist(),
                       "harmonic": equivalent_conicity(amps, geo, "harmonic", rigid=rc).tolist()}
    jumps = np.nonzero(np.abs(np.diff(rc.left.s_w)) > 2e-3)[0]
    out["left_contact_jumps"] = [{"y_mm": float(0.5 * (ys[k] + ys[k + 1]) * 1e3),
                                  "s_w_from_mm": float(rc.left.s_w[k] * 1e3),
                                  "s_w_to_mm": float(rc.left.s_w[k + 1] * 1e3),
                                  "delta_r_from_mm": float(rc.delta_r[k] * 1e3),
                                  "delta_r_to_mm": float(rc.delta_r[k + 1] * 1e3)} for k in jumps]
    out["flange_contact_onset_mm"] = flange_contact_onset(geo) * 1e3
    sel = np.isin(np.round(ys * 1e3, 3), [0, 1, 2, 3, 4, 5, 6, 6.5, 7, 8])
    out["rigid"] = {k: v.tolist() for k, v in {
        "y_mm": ys[sel] * 1e3, "z_w_mm": rc.z_w[sel] * 1e3, "phi_mrad": rc.phi[sel] * 1e3,
        "delta_r_mm": rc.delta_r[sel] * 1e3, "s_w_left_mm": rc.left.s_w[sel] * 1e3,
        "s_r_left_mm": rc.left.s_r[sel] * 1e3, "delta_left": rc.left.delta[sel],
        "s_w_right_mm": rc.right.s_w[sel] * 1e3, "delta_right": rc.right.delta[sel],
        "r_left_mm": rc.left.r[sel] * 1e3}.items()}

    # yaw: rigid contact with and without 5 mrad yaw
    yy = np.arange(-6e-3, 6e-3 + 1e-9, 0.25e-3)
    r0_, r5 = rigid_contact(yy, 0.0, geo), rigid_contact(yy, 5e-3, geo)
    same = np.abs(r5.left.s_w - r0_.left.s_w) < 2e-3
    out["yaw_5mrad"] = {"d_phi_max_mrad": float(np.max(np.abs(r5.phi - r0_.phi)) * 1e3),
                        "d_z_max_um": float(np.max(np.abs(r5.z_w - r0_.z_w)) * 1e6),
                        "d_s_w_max_mm_same_branch": float(np.max(np.abs(r5.left.s_w - r0_.left.s_w)[same]) * 1e3),
                        "x_max_mm": float(np.max(np.abs(r5.left.x)) * 1e3),
                        "branch_changes": int(np.sum(~same)), "of": int(yy.size)}

    # table
    if table is None:
        table = ContactTable.build(geo)
    out["table"] = {"shape": list(table.shape), "build_seconds": table.meta.get("build_seconds"),
                    "bytes": int(sum(v.nbytes for v in table.values.values()))}
    sets = {"contact": contact_poses(n_test, geometry=geo, seed=2), "box": random_poses(n_test, seed=1)}
    searched = {}
    for name, P in sets.items():
        L, R = wheelset_contact(P, geo)
        searched[name] = (L, R)
        TL, TR = table.lookup(P)
        res = {}
        for side, ref, tb in (("left", L, TL), ("right", R, TR)):
            res[side] = {q: _err_stats(tb[q] - getattr(ref, q)) for q in ("s_w", "s_r", "penetration", "delta", "r")}
            ok = tb["cell_spread"] < 1e-3
            res[side]["s_w_cells_without_jump"] = _err_stats((tb["s_w"] - ref.s_w)[ok])
            res[side]["frac_cells_with_jump"] = float(np.mean(~ok))
        out["table"][name] = res

    # nets
    Xc, Xb = sets["contact"], sets["box"]
    Yc = np.stack([searched["contact"][0].s_r, searched["contact"][0].s_w], 1)
    Yb = np.stack([searched["box"][0].s_r, searched["box"][0].s_w], 1)
    nets = {}
    for kind in ("paper", "phases"):
        w, info = build_net(kind, geo)
        ev = {}
        for name, X, Y in (("box", Xb, Yb), ("contact", Xc, Yc)):
            e = net_forward(w, X) - Y
            ev[name] = {"s_r": _err_stats(e[:, 0]), "s_w": _err_stats(e[:, 1])}
        nets[kind] = {"info": info, "errors": ev}
        if out_dir is not None:
            save_net_npz(w, Path(out_dir) / f"contact_net_{kind}.npz")
        if kind == "phases":
            w_best = w
    out["nets"] = nets
    if out_dir is not None:
        table.save_npz(Path(out_dir) / "contact_table.npz")

    # rates
    p1 = Xc[0]
    big = Xc[:1000]
    t0 = time.perf_counter()
    wheelset_contact(big, geo)
    search_vec = big.shape[0] / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    for _ in range(5):
        table.lookup(Xc)
    table_vec = 5 * Xc.shape[0] / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    for _ in range(50):
        net_forward(w_best, Xc)
    net_vec = 50 * Xc.shape[0] / (time.perf_counter() - t0)
    out["rates_per_second"] = {
        "search_per_call": _rate(lambda: wheelset_contact(p1, geo), 20),
        "search_vectorised": search_vec,
        "table_per_call": _rate(lambda: table.lookup(p1), 300),
        "table_vectorised": table_vec,
        "net_per_call": _rate(lambda: net_forward(w_best, p1), 2000),
        "net_vectorised": net_vec,
        "note": "search and table give both wheels and all quantities; the net gives s_r, s_w of the left wheel",
    }
    return out


if __name__ == "__main__":  # python -m railcosim.vehicle.contact [OUT_DIR]: print the numbers as JSON
    import json
    import sys

    result = report(out_dir=sys.argv[1] if len(sys.argv) > 1 else None)
    print(json.dumps(result, indent=1, default=float))
