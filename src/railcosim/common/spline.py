"""The not-a-knot cubic spline through samples on an even grid, with numpy alone.

scipy.interpolate.CubicSpline computes the same spline (its default boundary condition); this module exists
because importing scipy.interpolate costs 0.2-0.4 s (it pulls scipy.special, scipy.optimize and scipy's array
API layer), and a car's run needs its track's spline before its first step: that import was a quarter of the
flagship's stepping time, spent before it. `cubic_spline` gives this module's spline on an even grid (every
track the package makes: synthesised, resampled from a measurement, subdivided for rail defects) and scipy's
CubicSpline on any other. tests/test_track.py checks values and derivatives against CubicSpline's.

The slopes s_i at the knots solve the tridiagonal system of C2 continuity (de Boor, A Practical Guide to Splines,
1978, ch. IV; the same rows as scipy's), with the not-a-knot ends (the third derivative continuous across the
second and the second-to-last knot). It is solved by the Thomas algorithm, without pivoting: on an even grid of
spacing h the eliminated diagonal starts at h, 2h, 3.5h and tends to (2 + sqrt 3) h, the last not-a-knot row
leaves about 0.46 h, so no pivot is small (scipy's banded solver pivots, for any grid).
"""

from __future__ import annotations

import numpy as np

__all__ = ["NotAKnotSpline", "cubic_spline"]

# spacings equal to this fraction of their mean count as an even grid
EVEN_GRID_TOLERANCE = 1e-9


def cubic_spline(x, y):
    """The not-a-knot cubic spline through (x, y), called as ``spline(x, nu)`` for its *nu*-th derivative: this
    module's on an even grid of four knots or more, else scipy.interpolate.CubicSpline's (the same spline)."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1 and x.size >= 4:
        dx = np.diff(x)
        mean = (x[-1] - x[0]) / (x.size - 1)
        if mean > 0 and np.max(np.abs(dx - mean)) <= EVEN_GRID_TOLERANCE * mean:
            return NotAKnotSpline(x, y)
    from scipy.interpolate import CubicSpline

    return CubicSpline(x, y)


class NotAKnotSpline:
    """The not-a-knot cubic spline through (x_i, y_i), x an even grid (`cubic_spline` checks it), y of shape (n,)
    or (n, m) (m curves on the same knots); four knots or more. ``spline(x, nu)`` is its *nu*-th derivative (0-3) at *x*, extrapolated
    by the end pieces beyond the knots (the caller bounds x). The pieces' coefficients are in ``c`` as in
    scipy.interpolate.PPoly: ``c[k, i]`` multiplies ``(x - x_i)^(3-k)``."""

    def __init__(self, x, y):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if x.ndim != 1 or x.size < 4:
            raise ValueError(f"a not-a-knot spline needs at least 4 knots in a 1-D array, got shape {x.shape}")
        if y.shape[0] != x.size:
            raise ValueError(f"y has {y.shape[0]} samples for {x.size} knots")
        dx = np.diff(x)
        if not np.all(dx > 0):
            raise ValueError("the knots must be strictly increasing")
        self.x = x
        self.c = _coefficients(x, dx, y.reshape(x.size, -1)).reshape((4, x.size - 1) + y.shape[1:])

    def __call__(self, x, nu: int = 0) -> np.ndarray:
        if nu not in (0, 1, 2, 3):
            raise ValueError(f"derivative order nu must be 0 to 3, got {nu}")
        x = np.asarray(x, dtype=float)
        i = np.clip(np.searchsorted(self.x, x, side="right") - 1, 0, self.x.size - 2)
        u = x - self.x[i]
        a, b, c, d = (self.c[k][i] for k in range(4))
        if self.c.ndim > 2:  # one curve per column: the offsets broadcast over them
            u = u.reshape(u.shape + (1,) * (self.c.ndim - 2))
        if nu == 0:
            return ((a * u + b) * u + c) * u + d
        if nu == 1:
            return (3.0 * a * u + 2.0 * b) * u + c
        if nu == 2:
            return 6.0 * a * u + 2.0 * b
        return 6.0 * a + 0.0 * u


def _coefficients(x: np.ndarray, dx: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The pieces' cubic coefficients (4, n - 1, m) from the knots' slopes."""
    n = x.size
    slope = np.diff(y, axis=0) / dx[:, None]
    # the rows: lower[i] s_{i-1} + diag[i] s_i + upper[i] s_{i+1} = rhs[i]
    lower, diag, upper = np.zeros(n), np.zeros(n), np.zeros(n)
    rhs = np.empty_like(y)
    lower[1:-1], diag[1:-1], upper[1:-1] = dx[1:], 2.0 * (dx[:-1] + dx[1:]), dx[:-1]
    rhs[1:-1] = 3.0 * (dx[1:, None] * slope[:-1] + dx[:-1, None] * slope[1:])
    span = x[2] - x[0]
    diag[0], upper[0] = dx[1], span
    rhs[0] = ((dx[0] + 2.0 * span) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / span
    span = x[-1] - x[-3]
    diag[-1], lower[-1] = dx[-2], span
    rhs[-1] = (dx[-1] ** 2 * slope[-2] + (2.0 * span + dx[-1]) * dx[-2] * slope[-1]) / span
    s = _thomas(lower, diag, upper, rhs)
    t = (s[:-1] + s[1:] - 2.0 * slope) / dx[:, None]
    return np.stack([t / dx[:, None], (slope - s[:-1]) / dx[:, None] - t, s[:-1], y[:-1]])


def _thomas(lower: np.ndarray, diag: np.ndarray, upper: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """The tridiagonal system's solution for each column of *rhs* (n, m). A loop over the rows in Python floats:
    the recurrence is sequential, and on lists it costs about 2 ms per 1000 rows and column."""
    n = diag.size
    lo, di, up = lower.tolist(), diag.tolist(), upper.tolist()
    pivot, ratio = [0.0] * n, [0.0] * n  # the eliminated diagonal, and upper over it
    pivot[0] = di[0]
    ratio[0] = up[0] / pivot[0]
    for i in range(1, n):
        pivot[i] = di[i] - lo[i] * ratio[i - 1]
        ratio[i] = up[i] / pivot[i]
    out = np.empty_like(rhs)
    for j in range(rhs.shape[1]):
        b = rhs[:, j].tolist()
        z = [0.0] * n
        z[0] = b[0] / pivot[0]
        for i in range(1, n):
            z[i] = (b[i] - lo[i] * z[i - 1]) / pivot[i]
        for i in range(n - 2, -1, -1):
            z[i] -= ratio[i] * z[i + 1]
        out[:, j] = z
    return out
