"""Wheelset poses for training and testing the contact models."""

from __future__ import annotations


import numpy as np

from railcosim.vehicle.contact.geometry import ContactGeometry
from railcosim.vehicle.contact.rigid import rigid_contact


PAPER_FREQUENCIES = (0.5, 0.25, 0.1667, 0.334)
"""Hz of the sinusoids of (y_w, z_w, phi, psi) in the paper's training run (lateral 0.5, vertical 0.25, roll
0.1667, yaw 0.334)."""

NET_RANGES = (8e-3, 0.1e-3, 2e-3, 5e-3)
"""Amplitudes (m, m, rad, rad) of (y_w, z_w, phi, psi) used here instead of the paper's, which are garbled in
its text (0.01 mm lateral would not move the contact point; 0.2 and 0.4 deg of roll and yaw are large)."""


def paper_training_poses(duration: float = 12.0, rate: float = 100.0, amplitudes=NET_RANGES,
                         frequencies=PAPER_FREQUENCIES, phases=None) -> tuple[np.ndarray, np.ndarray]:
    """Sinusoidal axle states the paper's way: (t, X) with X[:, c] = A_c sin(2 pi f_c t + phase_c), columns
    (y_w, z_w, phi, psi). The default 12 s is two periods of the slowest (roll) sinusoid. *phases* (rad) may be an
    array of shape (segments, 4): each row is one run of *duration*, concatenated."""
    t = np.arange(0.0, duration, 1.0 / rate)
    A = np.asarray(amplitudes, dtype=float)
    f = np.asarray(frequencies, dtype=float)
    ph = np.zeros((1, 4)) if phases is None else np.atleast_2d(np.asarray(phases, dtype=float))
    X = np.concatenate([A * np.sin(2 * np.pi * f * t[:, None] + p) for p in ph])
    tt = np.concatenate([t + i * duration for i in range(ph.shape[0])])
    return tt, X


def random_poses(n: int, amplitudes=NET_RANGES, seed: int = 1) -> np.ndarray:
    """n poses uniform in the box +-amplitudes (independent of the sinusoids), seeded."""
    A = np.asarray(amplitudes, dtype=float)
    return np.random.default_rng(seed).uniform(-A, A, size=(n, 4))


def contact_poses(n: int, y_max: float = 7e-3, psi_max: float = 5e-3, droll: float = 0.2e-3,
                  pen_max: float = 0.1e-3, seed: int = 2, geometry: ContactGeometry | None = None) -> np.ndarray:
    """n poses near the rigid contact, as a running wheelset has them: y_w uniform in +-y_max, psi in +-psi_max,
    roll the rigid-contact roll plus uniform +-droll, z_w the rigid-contact height lowered by 0 .. pen_max."""
    rng = np.random.default_rng(seed)
    y = rng.uniform(-y_max, y_max, n)
    psi = rng.uniform(-psi_max, psi_max, n)
    rc = rigid_contact(y, psi, geometry=geometry)
    phi = rc.phi + rng.uniform(-droll, droll, n)
    z = rc.z_w - rng.uniform(0.0, pen_max, n)
    return np.stack([y, z, phi, psi], axis=1)


