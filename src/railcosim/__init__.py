"""railcosim: co-simulation of rail vehicles from exchangeable FMI 2.0 Co-Simulation units.

The public API (docs/api.md)::

    import railcosim
    run = railcosim.simulate(railcosim.load_scenario("straight-80kmh", simulation={"duration_s": 10.0}))
    run.time, run["carbody.sensor[1].a[3]"], run.summary["wz_vertical_mean"]

Its names load on first use, so that ``import railcosim`` (and the command line) starts fast.
"""

import time as _time
from typing import TYPE_CHECKING

from railcosim.common.version import __version__

STARTED = _time.perf_counter()
"""When the package was first imported: a command's end-to-end time counts from here (the interpreter's own
start, some 20 ms, before it)."""

__all__ = ["load_scenario", "shipped_scenarios", "simulate", "rig", "compare", "optimize", "diagnose", "build_unit",
           "Scenario", "ScenarioError", "Simulation", "RigRun", "ComparisonRun", "GARun", "GAConfig", "Diagnosis",
           "Unit", "__version__"]

if TYPE_CHECKING:  # for type checkers and editors; at run time __getattr__ imports them
    from railcosim.api import (ComparisonRun, Diagnosis, GAConfig, GARun, RigRun, Scenario, ScenarioError,
                               Simulation, Unit, build_unit, compare, diagnose, load_scenario, optimize, rig,
                               shipped_scenarios, simulate)


def __getattr__(name: str):
    if name in __all__:
        from railcosim import api

        return getattr(api, name)
    raise AttributeError(f"module 'railcosim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
