"""Wheel and rail profiles from SIMPACK profile files (``.prw`` wheel, ``.prr`` rail), with a smooth evaluator.

File format (as written by SIMPACK and read by CONTACT): a ``header.begin ... header.end`` block (``version``,
``type`` 0 = rail, 1 = wheel) and a ``spline.begin ... spline.end`` block of ``key = value`` settings holding a
``point.begin ... point.end`` block of ``y z [weight]`` lines. ``!`` starts a comment (also a whole commented-out
data line). The settings carry their processing step number in the file's own comments, and are applied in that
order to the points as read:

1. ``point.dist.min``: drop a point closer than this to the previous kept one (lengths unit; 0 keeps all);
2. ``shift.y``, ``shift.z``: add to every point (lengths unit);
3. ``rotate``: rotation about x; only 0 is accepted (SIMPACK's sign convention for it is not documented here);
4. ``bound.y.min/max``: drop points outside (only when min < max), ``bound.z.min/max``: clip z (likewise);
5. ``mirror.y``, ``mirror.z``: 1 negates y, z;
6. ``inversion``: 1 reverses the point order;
7. ``units.len.f``: lengths unit per metre (1000 for mm): coordinates are divided by it to give metres.

Profile frame, after these steps (SIMPACK's convention, the same for wheel and rail): y_p positive towards the
field side (away from the track centre), z_p positive **downwards**. So the wheel's flange is at negative y_p
and points to +z_p (a wheel point with larger z_p has a larger radius), and rail depth below the origin is +z_p.
SIMPACK lists wheel points with y_p descending and rail points ascending (the material on the right when walking
along the points); here the arrays are stored with y_p ascending whatever the file order, because the evaluator
is a function z_p(y_p).

- S1002 (``MBench_S1002_v3.prw``): origin at the nominal rolling (tape) circle, y_p = 0, z_p = 0; the flange back
  is at y_p = -70 mm (the file lists the mirrored profile, ``mirror.y = 1``, ``inversion = 1``).
- UIC60 (``MBench_UIC60_v3.prr``): already inclined at 1:40 (its comment says "already canted"), origin at the
  highest point of the inclined head; the gauge point 14 mm below it is at y_p = -43.03 mm.

The evaluator interpolates the points with a cubic spline z_p(y_p) (``approx.smooth`` is recorded but not applied;
``smoothing=`` asks for scipy's ``make_smoothing_spline`` instead). For these design profiles the interpolant gives
back the design arc radii (rail 300/80/13 mm, wheel flange 20/12 mm, fillet 13 mm) to within 0.1 %.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline, PPoly, make_smoothing_spline
from scipy.optimize import brentq

from railcosim.common.paths import project_root

__all__ = ["Profile", "load_profile", "default_wheel_path", "default_rail_path", "profile_width_at_depth",
           "coned_wheel"]

WHEEL = "wheel"
RAIL = "rail"

_SECTIONS = ("header", "spline", "point")
_HEADER_KEYS = {"version": int, "type": int}
_SPLINE_KEYS: dict[str, type] = {
    "approx.smooth": float,
    "file": str,
    "file.mtime": float,
    "comment": str,
    "type": int,
    "point.dist.min": float,
    "shift.y": float,
    "shift.z": float,
    "rotate": float,
    "bound.y.min": float,
    "bound.y.max": float,
    "bound.z.min": float,
    "bound.z.max": float,
    "mirror.y": int,
    "mirror.z": int,
    "inversion": int,
    "units.len": str,
    "units.ang": str,
    "units.len.f": float,
    "units.ang.f": float,
}
_SPLINE_DEFAULTS: dict[str, Any] = {
    "approx.smooth": 0.0,
    "point.dist.min": 0.0,
    "shift.y": 0.0,
    "shift.z": 0.0,
    "rotate": 0.0,
    "bound.y.min": 1.0,
    "bound.y.max": 0.0,
    "bound.z.min": 1.0,
    "bound.z.max": 0.0,
    "mirror.y": 0,
    "mirror.z": 0,
    "inversion": 0,
    "units.len.f": 1.0,
    "units.ang.f": 1.0,
}


def default_wheel_path() -> Path:
    return project_root() / "data" / "profiles" / "MBench_S1002_v3.prw"


def default_rail_path() -> Path:
    return project_root() / "data" / "profiles" / "MBench_UIC60_v3.prr"


@dataclass
class Profile:
    """A wheel or rail profile in its own frame (y_p towards the field side, z_p downwards, metres).

    ``y`` is strictly ascending; ``z`` the matching heights. ``settings`` holds the file's header and spline keys
    as read (lengths still in the file's unit). The evaluator methods take y_p in metres and broadcast.
    """

    y: np.ndarray
    z: np.ndarray
    kind: str
    name: str
    path: str = ""
    settings: dict[str, Any] = field(default_factory=dict)
    smoothing: float | None = None
    _spline: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.y = np.asarray(self.y, dtype=float)
        self.z = np.asarray(self.z, dtype=float)
        if self.kind not in (WHEEL, RAIL):
            raise ValueError(f"{self.name}: kind must be '{WHEEL}' or '{RAIL}', got {self.kind!r}")
        if self.y.ndim != 1 or self.y.shape != self.z.shape or self.y.size < 4:
            raise ValueError(f"{self.name}: need at least 4 (y, z) points of equal count")
        if np.any(np.diff(self.y) <= 0):
            raise ValueError(f"{self.name}: y must be strictly ascending")
        if self.smoothing is None:
            # not-a-knot interpolation: exact at the points, which for design profiles are exact arc points
            self._spline = CubicSpline(self.y, self.z)
        else:
            self._spline = make_smoothing_spline(self.y, self.z, lam=self.smoothing)

    # --- evaluator -------------------------------------------------------------------------------------------

    @property
    def y_min(self) -> float:
        return float(self.y[0])

    @property
    def y_max(self) -> float:
        return float(self.y[-1])

    def eval3(self, y):
        """(z_p, dz_p/dy_p, d2z_p/dy_p2) at y_p in one pass (the contact search's hot loop): one interval search
        for all three instead of one each."""
        y = np.asarray(y, dtype=float)
        x, c = self._spline.x, self._spline.c
        i = np.clip(np.searchsorted(x, y, side="right") - 1, 0, x.size - 2)
        t = y - x[i]
        c0, c1, c2, c3 = c[0, i], c[1, i], c[2, i], c[3, i]
        return ((c0 * t + c1) * t + c2) * t + c3, (3 * c0 * t + 2 * c1) * t + c2, 6 * c0 * t + 2 * c1

    def z_at(self, y):
        """z_p(y_p), m. Outside [y_min, y_max] the spline extrapolates: callers mask by the range."""
        return self._spline(y)

    def dz_dy(self, y):
        return self._spline(y, 1)

    def d2z_dy2(self, y):
        """1/m."""
        return self._spline(y, 2)

    def curvature(self, y):
        """Signed lateral curvature of the body's surface, 1/m: positive where the surface is convex (its centre of
        curvature inside the material), as Hertz theory wants. The rail's material is below its curve (+z_p side),
        the wheel's above it, so the same z_p'' > 0 is convex for a rail and concave for a wheel."""
        k = self.d2z_dy2(y) / (1.0 + self.dz_dy(y) ** 2) ** 1.5
        return k if self.kind == RAIL else -k


def _strip_comment(line: str) -> str:
    """Cut at the first ``!`` outside single or double quotes."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "!":
            return line[:i].strip()
    return line.strip()


_KEY_RE = re.compile(r"^([A-Za-z][A-Za-z0-9_.]*)\s*=\s*(.*)$")


def _convert(value: str, kind: type, where: str, key: str) -> Any:
    value = value.strip()
    if kind is str:
        if len(value) >= 2 and value[0] == value[-1] and value[0] in "'\"":
            return value[1:-1]
        return value
    try:
        number = float(value)
    except ValueError:
        raise ValueError(f"{where}: {key}: expected a number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{where}: {key}: not a finite number: {value!r}")
    if kind is int:
        if number != int(number):
            raise ValueError(f"{where}: {key}: expected an integer, got {value!r}")
        return int(number)
    return number


def load_profile(path: str | Path | None = None, kind: str | None = None, smoothing: float | None = None,
                 name: str | None = None) -> Profile:
    """Read a SIMPACK ``.prw``/``.prr`` file into a `Profile` (metres, profile frame: see the module docstring).

    *kind* ('wheel'/'rail') defaults to the header's ``type``; the file extension, when it is .prw or .prr, must
    agree with it. Every problem raises ValueError naming the file and the line.
    """
    if path is None:
        if kind == RAIL:
            path = default_rail_path()
        elif kind == WHEEL:
            path = default_wheel_path()
        else:
            raise ValueError("load_profile: give a path or kind='wheel'/'rail'")
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise ValueError(f"{path}: cannot read profile file: {exc}") from exc

    stack: list[str] = []
    header: dict[str, Any] = {}
    spline: dict[str, Any] = {}
    lines_of: dict[str, int] = {}
    points: list[tuple[float, float, float]] = []
    point_lines: list[int] = []
    seen: set[str] = set()
    last = 0
    for number, raw in enumerate(text.splitlines(), start=1):
        last = number
        where = f"{path}:{number}"
        line = _strip_comment(raw)
        if not line:
            continue
        m = re.fullmatch(r"([a-z]+)\.(begin|end)", line)
        if m and m.group(1) in _SECTIONS:
            section, what = m.groups()
            if what == "begin":
                expected_parent = "spline" if section == "point" else None
                parent = stack[-1] if stack else None
                if parent != expected_parent or section in seen:
                    raise ValueError(f"{where}: '{line}' not allowed here"
                                     + (f" (inside '{parent}')" if parent else "")
                                     + (" (a second one)" if section in seen else ""))
                stack.append(section)
                seen.add(section)
            else:
                if not stack or stack[-1] != section:
                    raise ValueError(f"{where}: '{line}' without matching '{section}.begin'"
                                     + (f" (open block: '{stack[-1]}')" if stack else ""))
                stack.pop()
            continue
        if not stack:
            raise ValueError(f"{where}: text outside any block: {raw.strip()!r}")
        block = stack[-1]
        if block == "point":
            fields = line.replace(",", " ").split()
            if len(fields) not in (2, 3):
                raise ValueError(f"{where}: a point line needs 2 or 3 numbers (y z [weight]), got {raw.strip()!r}")
            try:
                values = [float(f) for f in fields]
            except ValueError:
                raise ValueError(f"{where}: not a number in point line {raw.strip()!r}") from None
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"{where}: not a finite number in point line {raw.strip()!r}")
            points.append((values[0], values[1], values[2] if len(values) == 3 else 1.0))
            point_lines.append(number)
            continue
        m = _KEY_RE.match(line)
        if not m:
            raise ValueError(f"{where}: expected 'key = value' in block '{block}', got {raw.strip()!r}")
        key, value = m.groups()
        known = _HEADER_KEYS if block == "header" else _SPLINE_KEYS
        if key not in known:
            raise ValueError(f"{where}: unknown key '{key}' in block '{block}'; known: {', '.join(sorted(known))}")
        target = header if block == "header" else spline
        target[key] = _convert(value, known[key], where, key)
        lines_of[f"{block}.{key}"] = number

    if stack:
        raise ValueError(f"{path}:{last}: end of file inside block '{stack[-1]}'")
    for section in ("header", "spline", "point"):
        if section not in seen:
            raise ValueError(f"{path}:{last}: no '{section}.begin ... {section}.end' block")

    def at(key: str) -> str:
        return f"{path}:{lines_of.get(key, last)}"

    if "type" not in header:
        raise ValueError(f"{path}:{last}: header has no 'type' (0 = rail, 1 = wheel)")
    if header["type"] not in (0, 1):
        raise ValueError(f"{at('header.type')}: header type must be 0 (rail) or 1 (wheel), got {header['type']}")
    file_kind = WHEEL if header["type"] == 1 else RAIL
    ext_kind = {".prw": WHEEL, ".prr": RAIL}.get(path.suffix.lower())
    if ext_kind and ext_kind != file_kind:
        raise ValueError(f"{at('header.type')}: header type {header['type']} ({file_kind}) contradicts the "
                         f"file extension {path.suffix} ({ext_kind})")
    if kind is not None and kind != file_kind:
        raise ValueError(f"{at('header.type')}: asked for a {kind} profile, the file holds a {file_kind} profile")

    s = dict(_SPLINE_DEFAULTS)
    s.update(spline)
    for key in ("mirror.y", "mirror.z", "inversion"):
        if s[key] not in (0, 1):
            raise ValueError(f"{at('spline.' + key)}: {key} must be 0 or 1, got {s[key]}")
    if not s["units.len.f"] > 0:
        raise ValueError(f"{at('spline.units.len.f')}: units.len.f must be > 0, got {s['units.len.f']}")
    if s["rotate"] != 0.0:
        raise ValueError(f"{at('spline.rotate')}: rotate = {s['rotate']} is not supported (only 0)")
    if len(points) < 4:
        raise ValueError(f"{at('point.end') if 'point.end' in lines_of else path}: "
                         f"only {len(points)} points in the point block, need at least 4")

    pts = np.array(points, dtype=float)
    lines = np.array(point_lines)
    # 1: minimum point distance
    if s["point.dist.min"] > 0:
        keep = [0]
        for i in range(1, len(pts)):
            if math.hypot(*(pts[i, :2] - pts[keep[-1], :2])) >= s["point.dist.min"]:
                keep.append(i)
        pts, lines = pts[keep], lines[keep]
    # 2: shifts
    pts[:, 0] += s["shift.y"]
    pts[:, 1] += s["shift.z"]
    # 4: bounds (inactive when min >= max, which is how SIMPACK writes "off")
    if s["bound.y.min"] < s["bound.y.max"]:
        inside = (pts[:, 0] >= s["bound.y.min"]) & (pts[:, 0] <= s["bound.y.max"])
        pts, lines = pts[inside], lines[inside]
    if s["bound.z.min"] < s["bound.z.max"]:
        pts[:, 1] = np.clip(pts[:, 1], s["bound.z.min"], s["bound.z.max"])
    # 5: mirroring
    if s["mirror.y"]:
        pts[:, 0] = -pts[:, 0]
    if s["mirror.z"]:
        pts[:, 1] = -pts[:, 1]
    # 6: inversion of the order
    if s["inversion"]:
        pts, lines = pts[::-1], lines[::-1]
    # 7: to metres
    pts[:, :2] /= s["units.len.f"]

    if len(pts) < 4:
        raise ValueError(f"{path}: only {len(pts)} points left after point.dist.min/bounds, need at least 4")
    if pts[-1, 0] < pts[0, 0]:  # SIMPACK's wheel order (descending): store ascending
        pts, lines = pts[::-1], lines[::-1]
    dy = np.diff(pts[:, 0])
    bad = np.nonzero(dy <= 0)[0]
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(f"{path}:{lines[i]}: profile is not a function z(y): y is not strictly monotonic here "
                         f"(y = {pts[i - 1, 0] * 1e3:.6g} mm then {pts[i, 0] * 1e3:.6g} mm, after mirroring)")

    settings = {**{f"header.{k}": v for k, v in header.items()}, **s}
    return Profile(pts[:, 0].copy(), pts[:, 1].copy(), file_kind, name or path.stem, str(path), settings, smoothing)


def profile_width_at_depth(rail: Profile, depth: float, top: float | None = None) -> tuple[float, float]:
    """The two y_p (m) where a rail profile is *depth* below its highest point (gauge side, field side)."""
    if rail.kind != RAIL:
        raise ValueError(f"{rail.name}: profile_width_at_depth needs a rail profile")
    yy = np.linspace(rail.y_min, rail.y_max, 4001)
    zz = rail.z_at(yy)
    i_top = int(np.argmin(zz))
    z_top = float(zz[i_top]) if top is None else top
    target = z_top + depth
    out = []
    for seg in (slice(0, i_top + 1), slice(i_top, None)):
        ys, zs = yy[seg], zz[seg] - target
        sign = np.nonzero(np.diff(np.sign(zs)))[0]
        if not sign.size:
            raise ValueError(f"{rail.name}: profile does not reach {depth * 1e3:.1f} mm below its top on one side")
        k = sign[-1] if seg.start == 0 else sign[0]  # the crossing nearest the top on each side
        out.append(brentq(lambda y: float(rail.z_at(y)) - target, ys[k], ys[k + 1], xtol=1e-12))
    return out[0], out[1]


def coned_wheel(cone_slope: float, base: Profile | None = None, y_rc: float = 0.0, step: float = 0.25e-3) -> Profile:
    """A coned wheel for verification: a pure cone tread joined to the flange of *base* (default S1002).

    The tread is the cone r = r0 - cone_slope (y_p - y_rc), in the profile frame z_p = z_p,base(y_rc) -
    cone_slope (y_p - y_rc) (the radius falls towards the field side, +y_p), through the base's nominal rolling
    circle y_rc (S1002: y_p = 0). Towards the flange it runs until it meets the base profile: at the crossing y_j
    of the cone line with the base nearest the flange, the base's flange side (y_p < y_j) is kept as it is, the
    cone replaces the rest out to the base's field-side end. The junction is a kink (the base is steeper there);
    the evaluator is exact on both sides of it: the base's own spline pieces for y_p < y_j and linear pieces on
    the cone, so the cone has zero curvature and the flange the base's curvatures (no spline ringing at the kink).

    The cone line meets the base on the flange side only if cone_slope exceeds the base's own taper at y_rc
    (S1002: 0.0336, its tread is concave there); for smaller slopes the cone would lie under the base over the
    whole flange side and ValueError is raised (likewise if the cone line passes above the flange top, slopes
    over 0.5). S1002: cone_slope 0.05 joins at y_p = -8.95 mm, 0.1 at -24.92 mm, 0.2 at -35.18 mm (the flange
    root fillet).
    """
    base = base if base is not None else load_profile(kind=WHEEL)
    lam = float(cone_slope)
    if not (math.isfinite(lam) and lam > 0):
        raise ValueError(f"coned_wheel: cone_slope must be > 0, got {cone_slope}")
    z_rc = float(base.z_at(y_rc))

    def d(y):  # base above the cone line (larger radius) where > 0
        return base.z_at(y) - (z_rc - lam * (np.asarray(y) - y_rc))

    y_top = float(base.y[np.argmax(base.z)])  # the flange top
    yy = np.arange(y_rc - 0.05e-3, y_top, -0.01e-3)  # from the rolling circle towards the flange top
    dd = d(yy)
    up = np.nonzero((dd[:-1] <= 0) & (dd[1:] > 0))[0]  # the cone line going under the base towards the flange
    if not up.size or np.any(dd[up[-1] + 1:] <= 0):
        raise ValueError(f"coned_wheel: a cone of slope {lam} does not meet {base.name} on the flange side (its "
                         f"taper at the rolling circle is {-float(base.dz_dy(y_rc)):.4f}; the cone must be steeper)")
    k = int(up[-1])
    y_j = brentq(lambda y: float(d(y)), yy[k + 1], yy[k], xtol=1e-13)
    # piecewise polynomial: the base's spline pieces up to y_j (the piece holding y_j cut there), then the cone
    sp = base._spline
    x, c = sp.x, sp.c
    i = int(np.searchsorted(x, y_j, side="right") - 1)
    cone_x = np.concatenate([[y_j], np.arange(y_j + step, base.y_max, step)[:-1], [base.y_max]])
    cone_c = np.zeros((4, cone_x.size - 1))
    cone_c[2] = -lam
    cone_c[3] = z_rc - lam * (cone_x[:-1] - y_rc)
    ppoly = PPoly(np.concatenate([c[:, :i + 1], cone_c], axis=1), np.concatenate([x[:i + 1], cone_x]),
                  extrapolate=True)
    keep = base.y < y_j - 1e-9
    y_pts = np.concatenate([base.y[keep], cone_x])
    z_pts = np.concatenate([base.z[keep], z_rc - lam * (cone_x - y_rc)])
    settings = dict(base.settings)
    settings.update({"cone_slope": lam, "cone_junction_y": y_j})
    prof = Profile(y_pts, z_pts, WHEEL, f"{base.name}+cone{lam:g}", base.path, settings, base.smoothing)
    prof._spline = ppoly
    return prof
