"""One wheelset of the TrackContact unit on its own: free, or held by lateral and yaw springs to a frame moving at
the speed, on a design track or a given alignment. The experiments of docs/verification.md (the kinematic
oscillation against Klingel's formula, the steering of a yawed wheelset, the filtering of short-wave alignment, the
linear critical speed of a restrained wheelset) run here.

The springs act through the unit's primary inputs, computed from the wheelset's outputs at every macro step (an
explicit coupling; the macro step is short against every period here). Units: SI throughout (m, rad, N, s).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

__all__ = ["WheelsetRun", "run_wheelset", "wheelset_unit", "zero_crossings", "growth_rate"]

OUTPUTS = ("r[2]", "phi[3]", "v[2]", "w[3]", "phi[1]", "r[3]", "wheel[1].N", "wheel[2].N", "wheel[1].Q",
           "wheel[2].Q", "wheel[1].Y", "wheel[2].Y", "wheel[1].flangeN", "wheel[2].flangeN")


@dataclass
class WheelsetRun:
    """Time histories (s and the OUTPUTS' units) of one wheelset run; ``values[name]`` per output name, and the
    unit's static figures: ``rolling_radius`` r0 (m) and ``speed`` V (m/s)."""

    time: np.ndarray
    values: dict[str, np.ndarray]
    speed: float
    rolling_radius: float
    parameters: dict = field(default_factory=dict)

    @property
    def y(self) -> np.ndarray:
        return self.values["r[2]"]

    @property
    def yaw(self) -> np.ndarray:
        return self.values["phi[3]"]


def wheelset_unit(cone_slope: float = 0.0, out_dir: str | Path | None = None) -> Path:
    """The TrackContact FMU with the S1002 table (cone_slope 0) or a coned tread of that slope (built once)."""
    from railcosim.fmi.build import build_dir, build_unit, ensure_unit

    if cone_slope == 0.0:
        return ensure_unit("TrackContact")
    out = Path(out_dir) if out_dir else build_dir() / "fmus" / "verification"
    fmu = out / f"TrackContact-cone-{cone_slope:g}.fmu"
    if not fmu.is_file():
        build_unit("TrackContact", out, start_values={"coneSlope": float(cone_slope)}, fmu_name=fmu.name)
    return fmu


def run_wheelset(speed: float, duration: float, *, cone_slope: float = 0.0, axle_load: float = 100e3,
                 k_y: float = 0.0, k_yaw: float = 0.0, lateral_force: tuple[float, float] = (0.0, 0.0),
                 yaw_torque: tuple[float, float] = (0.0, 0.0),
                 alignment: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
                 macro_step: float = 5e-4, parameters: dict | None = None, record_every: int = 4) -> WheelsetRun:
    """Run one wheelset at *speed* (m/s) for *duration* (s).

    axle_load: the vertical load of the suspension on the axle (N, down); k_y (N/m), k_yaw (N m/rad): springs to
    a frame that moves along the design track; lateral_force, yaw_torque: (value, duration) of a constant force (N)
    or torque (N m) from the start, to disturb the wheelset; alignment: s -> (y_a(s), dy_a/ds(s)) of both rails
    (m, 1), s = speed t. *parameters* go to the unit as they are (e.g. friction).
    """
    from railcosim.fmi.units import Unit

    unit = Unit.open(wheelset_unit(cone_slope), "wheelset")
    try:
        params = {"speed": float(speed), "coneSlope": float(cone_slope), **(parameters or {})}
        unit.initialize(params, inputs={"primary.f[3]": -float(axle_load)})
        r0 = unit.get(["rollingRadius"])["rollingRadius"]
        inputs = unit.ports(["primary.f[2]", "primary.t[3]", "track.alignment", "track.alignmentRate"])
        outputs = unit.ports(OUTPUTS)
        n = int(round(duration / macro_step))
        t = np.arange(n + 1) * macro_step
        if alignment is not None:
            ya, slope = alignment(speed * t)
            ya, rate = np.asarray(ya, dtype=float), speed * np.asarray(slope, dtype=float)
        else:
            ya = rate = np.zeros_like(t)
        rows = []
        y = unit.get_reals(outputs)
        for k in range(n):
            tk = t[k]
            inputs.values[0] = -k_y * y[0] + (lateral_force[0] if tk < lateral_force[1] else 0.0)
            inputs.values[1] = -k_yaw * y[1] + (yaw_torque[0] if tk < yaw_torque[1] else 0.0)
            inputs.values[2], inputs.values[3] = ya[k], rate[k]
            unit.set_reals(inputs)
            if k % record_every == 0:
                rows.append((tk, *y))
            unit.step(macro_step)
            y = unit.get_reals(outputs)
        rows.append((t[-1], *y))
    finally:
        unit.free()
    data = np.array(rows)
    return WheelsetRun(time=data[:, 0], values={name: data[:, 1 + i] for i, name in enumerate(OUTPUTS)},
                       speed=float(speed), rolling_radius=float(r0),
                       parameters={"cone_slope": cone_slope, "axle_load": axle_load, "k_y": k_y, "k_yaw": k_yaw})


def zero_crossings(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Times (s) at which x changes sign, linear between samples."""
    s = np.signbit(x)
    k = np.flatnonzero(s[1:] != s[:-1])
    return t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])


def growth_rate(t: np.ndarray, x: np.ndarray, below: float | None = None) -> float:
    """The exponential growth rate (1/s, < 0 decaying) of an oscillation, from its peaks' logarithms. *below*: only
    the peaks before the first that reaches this amplitude (the linear range: a growing oscillation ends in a limit
    cycle, where the rate reads zero)."""
    a = np.abs(x)
    k = np.flatnonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:])) + 1
    if below is not None:
        k = k[np.maximum.accumulate(a[k]) < below]
    if k.size < 3:
        raise ValueError("fewer than three peaks: no growth rate")
    return float(np.polyfit(t[k], np.log(a[k]), 1)[0])
