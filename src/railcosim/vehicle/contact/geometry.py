"""Wheel-rail contact geometry: the track's and the wheelset's dimensions, the profiles placed on them
(docs/contact.md)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from railcosim.vehicle.profiles import RAIL, WHEEL, Profile, load_profile, profile_width_at_depth

SIDES = ("left", "right")




@dataclass(frozen=True)
class TrackGeometry:
    """Straight track. Lengths in m; inclinations as tangents (1/40 = 0.025)."""

    gauge: float = 1.435
    gauge_depth: float = 0.014
    """Depth below the rail top at which the gauge is measured."""
    rail_inclination: float = 1 / 40
    """Tilt of the rails towards the track centre."""
    profile_inclination: float = 1 / 40
    """Tilt already in the rail profile file: MBench_UIC60_v3.prr is "already canted" (its comment; its head
    flanks slope 1:40 and 3:40 against the 1:20 of an upright UIC60, see `estimate_rail_inclination`). The profile
    is rotated by the difference only, so the default adds nothing."""


@dataclass(frozen=True)
class WheelsetGeometry:
    """Rigid wheelset. Lengths in m."""

    back_to_back: float = 1.360
    """Flange-back spacing."""
    nominal_radius: float = 0.43
    """r0: radius of the nominal rolling circle (a new DMU trailer wheel; not in the paper)."""
    flange_back_y: float = -0.070
    """y_p of the flange back in the wheel profile frame (S1002 file: origin at the tape circle, 70 mm from it)."""
    rolling_circle_offset: float = 0.070
    """Distance of the nominal rolling circle from the flange back (70 mm for S1002)."""


@dataclass
class ContactGeometry:
    """Profiles placed on a track and a wheelset; build with `make_geometry` or `default_geometry`."""

    wheel: Profile
    rail: Profile
    track: TrackGeometry
    wheelset: WheelsetGeometry
    e_w: float = field(init=False)
    """Axle coordinate of the wheel profile origin (m): y_axle = e_w + y_p for the left wheel."""
    e_r: float = field(init=False)
    """Track y of the rail profile origin (m): y_track = e_r + y_p for the left rail."""
    z_top: float = field(init=False)
    """Rail profile z_p of the rail's highest point (m); the track's z = 0 plane."""
    y_gauge: float = field(init=False)
    """Rail profile y_p of the gauge point (m)."""
    y_rc: float = field(init=False)
    """Wheel profile y_p of the nominal rolling circle (m)."""
    z_rc: float = field(init=False)
    """Wheel profile z_p at the nominal rolling circle (m): r = r0 + z_p - z_rc."""
    u_grid: np.ndarray = field(init=False, repr=False)
    u_lo: float = field(init=False)
    u_hi: float = field(init=False)
    """The wheel profile coordinates the search covers (m): the whole profile, or `u_range`."""

    coarse_step: float = 0.25e-3
    fine_step: float = 0.01e-3
    gauge_point_y: float | None = None
    """y_p of the gauge point when it is not on the evaluated profile (an inclined rail whose gauge flank had to be
    trimmed); None: found on the profile."""
    u_range: tuple[float, float] | None = None
    """Search only the part [lo, hi] (m) of the wheel profile (e.g. tread or flange, `wheel_part`); the profile
    and its spline stay whole, the coarse grid is the whole profile's grid inside the range plus its two ends.
    None: the whole profile."""

    def __post_init__(self) -> None:
        if self.wheel.kind != WHEEL or self.rail.kind != RAIL:
            raise ValueError("ContactGeometry: needs a wheel and a rail profile")
        ws, tr = self.wheelset, self.track
        self.e_w = ws.back_to_back / 2 - ws.flange_back_y
        self.y_rc = ws.flange_back_y + ws.rolling_circle_offset
        if not self.wheel.y_min <= self.y_rc <= self.wheel.y_max:
            raise ValueError(f"{self.wheel.name}: nominal rolling circle y_p = {self.y_rc} outside the profile")
        self.z_rc = float(self.wheel.z_at(self.y_rc))
        yy = np.linspace(self.rail.y_min, self.rail.y_max, 20001)
        self.z_top = float(np.min(self.rail.z_at(yy)))
        if self.gauge_point_y is None:
            self.y_gauge = profile_width_at_depth(self.rail, tr.gauge_depth, top=self.z_top)[0]
        else:
            self.y_gauge = float(self.gauge_point_y)
        self.e_r = tr.gauge / 2 - self.y_gauge
        n = int(round((self.wheel.y_max - self.wheel.y_min) / self.coarse_step))
        self.u_grid = np.linspace(self.wheel.y_min, self.wheel.y_max, n + 1)
        self.u_lo, self.u_hi = self.wheel.y_min, self.wheel.y_max
        if self.u_range is not None:
            lo, hi = max(float(self.u_range[0]), self.wheel.y_min), min(float(self.u_range[1]), self.wheel.y_max)
            if not hi - lo > 2 * self.coarse_step:
                raise ValueError(f"u_range {self.u_range} leaves less than two grid steps of the wheel profile")
            inner = self.u_grid[(self.u_grid > lo + 1e-9) & (self.u_grid < hi - 1e-9)]
            self.u_grid = np.concatenate([[lo], inner, [hi]])
            self.u_lo, self.u_hi = lo, hi

    def radius(self, u):
        """Wheel radius (m) at wheel profile coordinate u (m)."""
        return self.wheelset.nominal_radius + self.wheel.z_at(u) - self.z_rc

    def describe(self) -> dict[str, float]:
        """The placement numbers, for docs and checks (m)."""
        return {
            "e_w": self.e_w,
            "e_r": self.e_r,
            "z_top": self.z_top,
            "y_gauge": self.y_gauge,
            "y_rc": self.y_rc,
            "z_rc": self.z_rc,
            "rolling_circle_track_y": self.e_w + self.y_rc,
            "rail_top_track_y": self.e_r + float(self._y_top()),
        }

    def _y_top(self) -> float:
        yy = np.linspace(self.rail.y_min, self.rail.y_max, 20001)
        return float(yy[np.argmin(self.rail.z_at(yy))])


def _rotate_rail(rail: Profile, angle: float, gauge_depth: float) -> tuple[Profile, float]:
    """Tilt a rail profile by *angle* (rad) about its origin, the head towards the track centre (-y_p); also the
    gauge point's y_p, from the tilted points themselves (linear between points)."""
    c, s = math.cos(angle), math.sin(angle)
    y = c * rail.y + s * rail.z
    z = -s * rail.y + c * rail.z
    i_top = int(np.argmin(z))
    target = z[i_top] + gauge_depth
    k = np.nonzero((z[:i_top] >= target) & (z[1:i_top + 1] < target))[0]
    if not k.size:
        raise ValueError(f"{rail.name}: no gauge point {gauge_depth * 1e3:.1f} mm below the top after tilting")
    k = int(k[-1])
    y_gauge = float(y[k] + (target - z[k]) / (z[k + 1] - z[k]) * (y[k + 1] - y[k]))
    # a near-vertical flank may turn past vertical: cut the flanks where they get steeper than 1:40 from the
    # vertical (or overhang), below the gauge corner where a wheel does not reach, so that z(y) stays a function
    max_slope = 40.0
    keep = [i_top]
    for i in range(i_top - 1, -1, -1):
        dy = y[keep[-1]] - y[i]
        if dy <= 0 or abs(z[i] - z[keep[-1]]) > max_slope * dy:
            break
        keep.append(i)
    keep = keep[::-1]
    for i in range(i_top + 1, y.size):
        dy = y[i] - y[keep[-1]]
        if dy <= 0 or abs(z[i] - z[keep[-1]]) > max_slope * dy:
            break
        keep.append(i)
    tilted = Profile(y[keep], z[keep], RAIL, rail.name + f"+tilt{angle:.5f}", rail.path, dict(rail.settings),
                     rail.smoothing)
    return tilted, y_gauge


def make_geometry(wheel: Profile | None = None, rail: Profile | None = None, track: TrackGeometry | None = None,
                  wheelset: WheelsetGeometry | None = None) -> ContactGeometry:
    wheel = wheel if wheel is not None else load_profile(kind=WHEEL)
    rail = rail if rail is not None else load_profile(kind=RAIL)
    track = track or TrackGeometry()
    wheelset = wheelset or WheelsetGeometry()
    extra = math.atan(track.rail_inclination) - math.atan(track.profile_inclination)
    y_gauge = None
    if abs(extra) > 1e-12:
        rail, y_gauge = _rotate_rail(rail, extra, track.gauge_depth)
    return ContactGeometry(wheel, rail, track, wheelset, gauge_point_y=y_gauge)


@functools.lru_cache(maxsize=4)
def _default_geometry(r0: float) -> ContactGeometry:
    return make_geometry(wheelset=WheelsetGeometry(nominal_radius=r0))


def default_geometry(nominal_radius: float = 0.43) -> ContactGeometry:
    """S1002 on UIC60 1:40, gauge 1435 mm, back-to-back 1360 mm, r0 = *nominal_radius* (kept in memory)."""
    return _default_geometry(float(nominal_radius))


def estimate_rail_inclination(rail: Profile, depths=(0.020, 0.030), flank_slope: float = 1 / 20) -> float:
    """Inclination of a rail profile from its head flanks (tangent): an upright UIC60 head has both flanks at
    *flank_slope* outwards-down; inclining by i makes them (flank_slope - i) on the gauge side and (flank_slope + i)
    on the field side, so i is half the difference of the measured flank slopes."""
    g1, f1 = profile_width_at_depth(rail, depths[0])
    g2, f2 = profile_width_at_depth(rail, depths[1])
    dz = depths[1] - depths[0]
    gauge_slope = (g1 - g2) / dz
    field_slope = (f2 - f1) / dz
    return 0.5 * (field_slope - gauge_slope)


