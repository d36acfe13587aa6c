"""The paper's small neural net for the contact point (paper, "Contact Point and Contact Forces Model")."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from railcosim.vehicle.contact.geometry import ContactGeometry
from railcosim.vehicle.contact.poses import NET_RANGES, paper_training_poses, random_poses
from railcosim.vehicle.contact.search import contact_point


NET_LAYERS = (4, 7, 7, 2)
_NET_SHAPES = (("W1", (7, 4)), ("b1", (7,)), ("W2", (7, 7)), ("b2", (7,)), ("W3", (2, 7)), ("b3", (2,)))


def _unpack(p: np.ndarray) -> dict[str, np.ndarray]:
    out, k = {}, 0
    for name, shape in _NET_SHAPES:
        size = int(np.prod(shape))
        out[name] = p[k:k + size].reshape(shape)
        k += size
    return out


def net_forward(weights: dict[str, np.ndarray], X) -> np.ndarray:
    """Outputs (N, 2) = (s_r, s_w) of the left wheel (m) for inputs X (N, 4) = (y_w, z_w, phi, psi) in SI units.

    In C, per pose: xn[m] = (x[m] - x_offset[m]) / x_scale[m]; h1 = tanh(W1 xn + b1); h2 = tanh(W2 h1 + b2);
    out = (W3 h2 + b3) * y_scale + y_offset. W1 is 7x4, W2 7x7, W3 2x7, all row-major (row = neuron)."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    xn = (X - weights["x_offset"]) / weights["x_scale"]
    h1 = np.tanh(xn @ weights["W1"].T + weights["b1"])
    h2 = np.tanh(h1 @ weights["W2"].T + weights["b2"])
    return (h2 @ weights["W3"].T + weights["b3"]) * weights["y_scale"] + weights["y_offset"]


def net_jacobian(p: np.ndarray, xn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normalised outputs (N, 2) and their Jacobian (N, 2, n_weights) with respect to the packed weights."""
    w = _unpack(p)
    h1 = np.tanh(xn @ w["W1"].T + w["b1"])
    h2 = np.tanh(h1 @ w["W2"].T + w["b2"])
    out = h2 @ w["W3"].T + w["b3"]
    n = xn.shape[0]
    d2 = 1 - h2**2  # (N, 7)
    d1 = 1 - h1**2
    g2 = w["W3"][None, :, :] * d2[:, None, :]  # d out_o / d a2_j: (N, 2, 7)
    g1 = np.einsum("noj,jk->nok", g2, w["W2"]) * d1[:, None, :]  # d out_o / d a1_k: (N, 2, 7)
    J_W1 = g1[:, :, :, None] * xn[:, None, None, :]  # (N, 2, 7, 4)
    J_b1 = g1
    J_W2 = g2[:, :, :, None] * h1[:, None, None, :]  # (N, 2, 7, 7)
    J_b2 = g2
    J_W3 = np.zeros((n, 2, 2, 7))
    J_W3[:, 0, 0, :] = h2
    J_W3[:, 1, 1, :] = h2
    J_b3 = np.broadcast_to(np.eye(2), (n, 2, 2))
    J = np.concatenate([a.reshape(n, 2, -1) for a in (J_W1, J_b1, J_W2, J_b2, J_W3, J_b3)], axis=2)
    return out, J


def net_init(seed: int = 0) -> np.ndarray:
    """Packed random weights (Glorot-normal, zero biases for the output), seeded."""
    rng = np.random.default_rng(seed)
    parts = []
    for name, shape in _NET_SHAPES:
        if name.startswith("W"):
            parts.append(rng.normal(0.0, 1.0 / math.sqrt(shape[1]), shape).ravel())
        elif name == "b3":
            parts.append(np.zeros(shape))
        else:
            parts.append(rng.normal(0.0, 0.5, shape).ravel())
    return np.concatenate(parts)


def train_net(X, Y, seeds=(0, 1, 2, 3), max_nfev: int = 400, x_scale=None) -> tuple[dict[str, np.ndarray],
                                                                                       dict[str, Any]]:
    """Levenberg-Marquardt fit of the 4-7-7-2 net to targets Y (N, 2) (s_r, s_w in m) at inputs X (N, 4).

    Inputs are normalised by fixed scales (the training amplitudes unless *x_scale* is given), outputs by their
    mean and standard deviation. scipy's MINPACK 'lm' with the analytic Jacobian, from each seed's initial
    weights; the fit with the least training residual is kept. Deterministic for given data and seeds."""
    X = np.asarray(X, dtype=float)
    Y = np.asarray(Y, dtype=float)
    x_off = np.zeros(4)
    x_sc = np.max(np.abs(X), axis=0) if x_scale is None else np.asarray(x_scale, dtype=float)
    x_sc = np.where(x_sc > 0, x_sc, 1.0)
    y_off = Y.mean(axis=0)
    y_sc = Y.std(axis=0)
    y_sc = np.where(y_sc > 0, y_sc, 1.0)
    xn = (X - x_off) / x_sc
    yn = (Y - y_off) / y_sc

    def residual(p):
        w = _unpack(p)
        h1 = np.tanh(xn @ w["W1"].T + w["b1"])
        h2 = np.tanh(h1 @ w["W2"].T + w["b2"])
        return (h2 @ w["W3"].T + w["b3"] - yn).ravel()

    def jac(p):
        return net_jacobian(p, xn)[1].reshape(-1, p.size)

    t0 = time.perf_counter()
    best, runs = None, []
    for seed in seeds:
        sol = least_squares(residual, net_init(seed), jac=jac, method="lm", max_nfev=max_nfev)
        rms = float(np.sqrt(np.mean(sol.fun**2)))
        runs.append({"seed": int(seed), "rms_normalised": rms, "nfev": int(sol.nfev), "status": int(sol.status)})
        if best is None or rms < best[1]:
            best = (sol.x, rms, seed)
    weights = _unpack(best[0].copy())
    weights.update(x_offset=x_off, x_scale=x_sc, y_offset=y_off, y_scale=y_sc)
    info = {"seconds": time.perf_counter() - t0, "seed": int(best[2]), "runs": runs,
            "n_samples": int(X.shape[0]), "n_weights": int(best[0].size)}
    return weights, info


def left_targets(X, geometry: ContactGeometry | None = None) -> np.ndarray:
    """(s_r, s_w) of the left wheel (m) from the contact search at poses X (N, 4): the net's targets."""
    c = contact_point(np.asarray(X, dtype=float), "left", geometry)
    return np.stack([c.s_r, c.s_w], axis=1)


def training_set(kind: str = "phases", geometry: ContactGeometry | None = None, runs: int = 10,
                 duration: float = 12.0, rate: float | None = None, seed: int = 5,
                 amplitudes=NET_RANGES) -> tuple[np.ndarray, np.ndarray]:
    """Training inputs and targets (X, Y), 2400 poses by default.

    - 'paper': one run of the paper's sinusoids (12 s, 200 Hz). It traces a closed curve in the 4-D box (the
      frequencies are nearly 1/2, 1/4, 1/6 and 1/3 Hz, so the run repeats itself every 12 s).
    - 'phases': the same sinusoids in *runs* runs of 12 s with random phases (seeded), 20 Hz: the paper's recipe,
      spread over the box.
    - 'random': independent uniform poses in the box (not the paper's way; for comparison)."""
    if kind == "paper":
        _, X = paper_training_poses(duration, rate or 200.0, amplitudes)
    elif kind == "phases":
        ph = np.random.default_rng(seed).uniform(0, 2 * np.pi, (runs, 4))
        _, X = paper_training_poses(duration, rate or 20.0, amplitudes, phases=ph)
    elif kind == "random":
        X = random_poses(int(runs * duration * (rate or 20.0)), amplitudes, seed=seed)
    else:
        raise ValueError(f"kind must be 'paper', 'phases' or 'random', got {kind!r}")
    return X, left_targets(X, geometry)


def build_net(kind: str = "phases", geometry: ContactGeometry | None = None, seeds=(0, 1, 2), max_nfev: int = 300,
              **kw) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Training data of *kind* (see `training_set`) and the Levenberg-Marquardt fit; (weights, info)."""
    t0 = time.perf_counter()
    X, Y = training_set(kind, geometry, **kw)
    t_data = time.perf_counter() - t0
    weights, info = train_net(X, Y, seeds=seeds, max_nfev=max_nfev,
                              x_scale=np.asarray(kw.get("amplitudes", NET_RANGES), dtype=float))
    e = net_forward(weights, X) - Y
    info.update(kind=kind, data_seconds=t_data, train={"s_r": _err_stats(e[:, 0]), "s_w": _err_stats(e[:, 1])})
    return weights, info


def save_net_npz(weights: dict[str, np.ndarray], path: str | Path) -> Path:
    """The net's arrays (W1 7x4, b1, W2 7x7, b2, W3 2x7, b3, x_offset, x_scale, y_offset, y_scale) as float64."""
    import io

    from railcosim.common.results import atomic_write

    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v, dtype=np.float64) for k, v in weights.items()})
    return atomic_write(path, buf.getvalue())


def load_net_npz(path: str | Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as f:
        return {k: np.array(f[k]) for k in f.files}

def _err_stats(e: np.ndarray) -> dict[str, float]:
    a = np.abs(np.asarray(e, dtype=float))
    return {"max": float(a.max()), "rms": float(np.sqrt(np.mean(a**2))), "median": float(np.median(a)),
            "p95": float(np.percentile(a, 95)), "frac_over_1mm": float(np.mean(a > 1e-3))}
