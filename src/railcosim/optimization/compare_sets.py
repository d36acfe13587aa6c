"""Air suspension sets side by side on one scenario: the paper's normal, engineering and optimised sets.

Writes one run folder per set, and the paper's comparison figures: PSDs of the bogie frame's and the carbody's
vertical acceleration (Fig. 35), Wz along the route (Fig. 36), the loss angle from the rig (Fig. 37), and
``summary.json`` with each set's Wz and its change against the first set.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from railcosim.comfort.sperling import acceleration_psd, plot_psd, plot_wz_route, sperling_along_route
from railcosim.common.results import write_json
from railcosim.scenario.files import load_scenario
from railcosim.vehicle.simulate import run_scenario
from railcosim.vehicle.settings import settings_of
from railcosim.vehicle.car import SENSORS

__all__ = ["AirSet", "PAPER_SETS", "compare_sets"]


@dataclass
class AirSet:
    label: str
    diameter_mm: float
    length_m: float
    volume_l: float

    def overrides(self) -> list[str]:
        return [f"air_spring.pipeDiameter={self.diameter_mm * 1e-3!r}", f"air_spring.pipeLength={self.length_m!r}",
                f"air_spring.reservoirVolume={self.volume_l * 1e-3!r}"]

    def parameters(self) -> dict:
        return {"pipeDiameter": self.diameter_mm * 1e-3, "pipeLength": self.length_m,
                "reservoirVolume": self.volume_l * 1e-3}


PAPER_SETS = (AirSet("normal (Table 10, 1)", 40, 2.2, 40), AirSet("engineering", 30, 3.2, 100),
              AirSet("GA optimum of the paper", 44.8, 6.504, 176.1))


def _series(path: Path, names: list[str]) -> dict[str, np.ndarray]:
    from railcosim.vehicle.simulate import read_timeseries

    series, _ = read_timeseries(path)
    return {n: series[n] for n in names}


def compare_sets(scenario_path: str | Path, out_dir: str | Path, sets=PAPER_SETS, overrides: list[str] | None = None,
                 show_progress: bool = False) -> dict:
    from railcosim.common.results import claim, release

    out = Path(out_dir)
    theirs = claim(out)  # the sets' result folders go inside; a folder of the user's is refused
    try:
        return _compare_sets(scenario_path, out, sets, overrides, show_progress)
    finally:
        release(out, theirs)


def _compare_sets(scenario_path, out: Path, sets, overrides, show_progress) -> dict:
    from railcosim.fmi.build import ensure_unit
    from railcosim.common.plots import plot_rig
    from railcosim.airspring.rig import frequency_response, rig_job
    from railcosim.scenario.files import unit_parameters

    (out / "summary.json").unlink(missing_ok=True)
    overrides = list(overrides or [])
    runs = []
    for k, s in enumerate(sets):
        folder = out / f"set{k + 1}"
        scenario = load_scenario(scenario_path, overrides + s.overrides())
        summary = run_scenario(scenario, folder, show_progress=show_progress)
        runs.append((s, scenario, summary, folder))
    base = runs[0][2]["wz_vertical_mean"]
    psd, routes, curves = {}, {}, []
    # the carbody where the summary's Wz is taken (the first of the scenario's comfort sensors)
    where = settings_of(runs[0][1]).comfort_sensors[0] + "_z"
    frame, carbody = SENSORS["bogie1_z"][0], SENSORS[where][0]
    for s, scenario, summary, folder in runs:
        st = settings_of(scenario)
        data = _series(folder / "timeseries.csv", ["time_s", frame, carbody])
        keep = data["time_s"] >= st.settle_s
        fs = 1.0 / st.output_interval_s
        psd[f"{s.label}: bogie frame"] = acceleration_psd(data[frame][keep], fs)
        psd[f"{s.label}: carbody"] = acceleration_psd(data[carbody][keep], fs)
        routes[s.label] = sperling_along_route(data[carbody][keep], fs, window_s=st.comfort_window_s)
        job = rig_job(scenario)
        curves.append(frequency_response(ensure_unit("AirSpring"), unit_parameters(scenario, "air_spring",
                                                                                   "AirSpring"),
                                         job.settings[0], label=s.label))
    plots = [plot_psd(psd, out / "psd_sets.png", "Vertical acceleration PSD of the three sets (Fig. 35)").name,
             plot_wz_route(routes, out / "wz_sets.png", f"Wz along the route, {SENSORS[where][1]} (Fig. 36)",
                           runs[0][2]["speed_kmh"]).name,
             plot_rig(curves, out / "loss_angle_sets.png", "Air spring of the three sets (Fig. 37)").name]
    summary = {
        "scenario": str(scenario_path),
        "sets": [{"label": s.label, "diameter_mm": s.diameter_mm, "length_m": s.length_m, "volume_l": s.volume_l,
                  "wz_vertical_mean": r["wz_vertical_mean"], "wz_lateral_mean": r["wz_lateral_mean"],
                  "change_from_first": r["wz_vertical_mean"] / base - 1, "folder": folder.name,
                  "peak_loss_angle_deg": c.peak_loss_angle_deg, "peak_frequency_hz": c.peak_frequency_hz}
                 for (s, _, r, folder), c in zip(runs, curves)],
        "files": plots,
    }
    write_json(out / "summary.json", summary)
    return summary


def sets_from_ga(summary_path: str | Path) -> AirSet:
    """The best set of a GA run's summary.json, for comparing it with the paper's."""
    best = json.loads(Path(summary_path).read_text())["best_set"]
    return AirSet("GA optimum (this model)", best["diameter_mm"], best["length_cm"] / 100, best["volume_l"])
