"""The exported car in an SSP engine that railcosim did not write: libcosim, the Open Simulation Platform's
co-simulation library, through libcosimpy (PyPI; the library's binary is in the wheel). docs/integration.md has
the recipe and the figures.

libcosim reads the package as it is: its eleven units and the Track unit, their connections and parameter
bindings. It steps them with its fixed-step algorithm: every unit from the others' outputs of the last
communication point, held constant over the step (Jacobi). That is a coarser coupling than railcosim's
Gauss-Seidel order with linear extrapolation, so it runs at a quarter of the master's macro step.
"""

from __future__ import annotations

import numpy as np
import pytest

import railcosim
from railcosim.comfort.sperling import sperling_along_route
from railcosim.vehicle.ssp import export_ssp
from railcosim.vehicle.car import SENSORS
from railcosim.vehicle.settings import settings_of

libcosimpy = pytest.importorskip("libcosimpy", reason="libcosimpy is not installed: pip install 'railcosim[test]'")

STEP_S = 2.5e-4  # libcosim's step: a quarter of the scenario's 1 ms


def run_in_libcosim(package, step_s: float, duration_s: float, interval_s: float, variables: list[str]) -> dict:
    """The package run in libcosim for *duration_s*: each of *variables* ('instance.variable') every *interval_s*."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(package), step_size=int(round(step_s * 1e9)))  # in ns
    assert execution.num_slaves() == 12
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    refs = []
    for name in variables:
        instance, _, variable = name.partition(".")
        index = execution.slave_index_from_instance_name(instance)
        refs.append((index, {v.name.decode(): v.reference for v in execution.slave_variables(index)}[variable]))
    per = int(round(interval_s / step_s))
    rows = []
    for _ in range(int(round(duration_s / interval_s))):
        assert execution.step(per)
        rows.append([observer.last_real_values(index, [ref])[0] for index, ref in refs])
    values = np.array(rows)
    return {"time_s": interval_s * np.arange(1, len(rows) + 1), **{n: values[:, k] for k, n in enumerate(variables)}}


def test_the_exported_car_rides_in_libcosim_as_in_railcosim(tmp_path):
    scenario = railcosim.load_scenario("straight-80kmh")
    ours = railcosim.simulate(scenario).summary
    package = export_ssp(scenario, tmp_path / "car.ssp")
    s = settings_of(scenario)
    sensors = [f"{name}_{axis}" for name in s.comfort_sensors for axis in ("z", "y")]
    series = run_in_libcosim(package, STEP_S, s.duration_s, s.output_interval_s, [SENSORS[n][0] for n in sensors])
    keep = series["time_s"] >= s.settle_s
    wz = {}
    for direction, axis in (("vertical", "z"), ("lateral", "y")):
        wz[direction] = np.mean([sperling_along_route(series[SENSORS[n][0]][keep], 1.0 / s.output_interval_s,
                                                      window_s=s.comfort_window_s, direction=direction,
                                                      method=s.comfort_method).mean
                                 for n in sensors if n.endswith(axis)])
    assert wz["vertical"] == pytest.approx(ours["wz_vertical_mean"], rel=0.01)
    assert wz["lateral"] == pytest.approx(ours["wz_lateral_mean"], rel=0.01)
    assert wz["vertical"] != ours["wz_vertical_mean"]  # another engine's stepping, not our run read back
