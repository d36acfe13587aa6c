"""The settings of a run of the car: the scenario's [simulation] table, each value checked against its range."""

from __future__ import annotations

import math
from dataclasses import dataclass

from railcosim.scenario.files import Scenario

__all__ = ["SimulationSettings", "settings_of", "check_memory", "FLOOR"]

FLOOR = ("carbody_front", "carbody_mid", "carbody_rear")


@dataclass
class SimulationSettings:
    speed_kmh: float = 80.0
    duration_s: float = 30.0
    macro_step_s: float = 1e-3
    output_interval_s: float = 5e-3
    order: str = "gauss-seidel"
    extrapolation: str = "linear"
    ramp_s: float = 2.0           # the irregularities fade in over this time
    settle_s: float = 5.0         # left out of the comfort evaluation
    comfort_window_s: float = 5.0
    comfort_method: str = "equivalent"  # Wz per window: "equivalent" (4.42 a_w^0.3) or "spectral" (the line sum)
    comfort_sensors: tuple = FLOOR      # the floor sensors whose mean Wz the summary reports


MAX_SPEED_KMH = 600.0     # above any rail vehicle in service
MAX_DURATION_S = 3600.0   # an hour of track; longer runs are a route split into runs
MAX_RUN_BYTES = 4 * 1024 ** 3  # the time series and the track inputs a run holds in memory
MAX_OUTPUT_INTERVAL_S = 0.01  # 100 Hz: Sperling's and the comparison's bands reach 30-40 Hz
MIN_COMFORT_WINDOW_S = 0.5    # a Sperling window holds at least one period of the band's lowest frequency


def _finite(value) -> bool:
    """A finite number (an int too large for a float is not)."""
    try:
        return math.isfinite(value)
    except (OverflowError, TypeError):
        return False


def settings_of(scenario: Scenario) -> SimulationSettings:
    """The run's settings from the scenario's [simulation] table, each checked against its range (finite numbers
    only); a message gives the range and, where it depends on other values, those values and where they came from
    (a file's line, or --set)."""
    table = dict(scenario.get("simulation") or {})
    if "speed_kmh" not in table:
        raise scenario.error("simulation.speed_kmh", "missing: the car's speed in km/h (e.g. speed_kmh = 80)")
    if "comfort_sensors" in table:
        table["comfort_sensors"] = tuple(table["comfort_sensors"])
    s = SimulationSettings(**{k: table[k] for k in table})
    for key in ("speed_kmh", "duration_s", "macro_step_s", "output_interval_s", "ramp_s", "settle_s",
                "comfort_window_s"):
        value = getattr(s, key)
        if not _finite(value):
            shown = repr(value) if len(repr(value)) < 40 else f"{repr(value)[:20]}... ({len(repr(value))} digits)"
            raise scenario.error(f"simulation.{key}", f"{shown} is not a finite number")

    def given(key: str) -> str:
        return f"simulation.{key} = {getattr(s, key)!r} ({scenario.where('simulation.' + key)})"

    ranges = [  # key, low, high, low included, high included, the values the range follows from
        ("speed_kmh", 0.0, MAX_SPEED_KMH, False, True, []),
        ("duration_s", 0.0, MAX_DURATION_S, False, True, []),
        ("macro_step_s", 1e-6, 0.05, True, True, []),
        ("output_interval_s", s.macro_step_s, MAX_OUTPUT_INTERVAL_S, True, True, ["macro_step_s"]),
        ("ramp_s", 0.0, s.duration_s, True, True, ["duration_s"]),
        ("settle_s", 0.0, s.duration_s, True, False, ["duration_s"]),
        ("comfort_window_s", MIN_COMFORT_WINDOW_S, s.duration_s - s.settle_s, True, True,
         ["duration_s", "settle_s"]),
    ]
    for key, low, high, low_in, high_in, after in ranges:
        value = getattr(s, key)
        if not ((value >= low if low_in else value > low) and (value <= high if high_in else value < high)):
            bounds = f"{'[' if low_in else '('}{low:g}, {high:g}{']' if high_in else ')'}"
            follows = f", from {' and '.join(given(k) for k in after)}" if after else ""
            raise scenario.error(f"simulation.{key}", f"{value!r} is outside its range {bounds}{follows}")
    ratio = s.output_interval_s / s.macro_step_s
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise scenario.error("simulation.output_interval_s", f"{s.output_interval_s!r} s is not a whole multiple of "
                                                             f"the macro step, {given('macro_step_s')}")
    choices = [("order", ("jacobi", "gauss-seidel")), ("extrapolation", ("constant", "linear")),
               ("comfort_method", ("equivalent", "spectral")), ("comfort_sensors", FLOOR)]
    for key, allowed in choices:
        values = getattr(s, key) if key == "comfort_sensors" else (getattr(s, key),)
        bad = [v for v in values if v not in allowed]
        if bad or not values:
            raise scenario.error(f"simulation.{key}", f"{bad[0] if bad else 'an empty list'!r} is not one of "
                                                      f"{', '.join(repr(a) for a in allowed)}")
    return s


def check_memory(scenario: Scenario, s: SimulationSettings, length_m: float, ds_m: float, n_columns: int) -> None:
    """Refuse a run that would hold more than MAX_RUN_BYTES, before it allocates anything: its time series
    (*n_columns* recorded values per row), the track's inputs to the wheelsets at every step (four quantities at
    eight wheels) and the synthetic track over *length_m* sampled every *ds_m* (the FFT's work arrays, about 16 values
    a point)."""
    steps = s.duration_s / s.macro_step_s
    rows = steps / max(1, round(s.output_interval_s / s.macro_step_s))
    need = 8.0 * (rows * (n_columns + 1) + steps * 32 + 16 * length_m / ds_m)
    if need > MAX_RUN_BYTES:
        raise scenario.error("simulation.duration_s", f"the run would hold {need / 1024 ** 3:.1f} GiB of time series, "
                                                      f"track and inputs (limit {MAX_RUN_BYTES / 1024 ** 3:g} GiB): "
                                                      "shorten it, or record less often (output_interval_s)")
