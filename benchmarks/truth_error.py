"""How close a diagnosis came to what its records allow: the truth's own effect scored as its candidates are.

The truth's effect at the truth's own values is scored as the diagnosis scores a candidate (after the recalibrated
parameters' step, over the recalibrated null's error), beside the ratio the claimed fit reached.

    python benchmarks/truth_error.py FOLDER [FOLDER ...] [--workers 2]

Each FOLDER is a case kept by `benchmarks/hidden_effects.py --keep DIR` (model.toml, truth.toml, record_*.csv and
the diagnosis/). No fit can go much below the truth's ratio: what is left there is the noise and the part of the
mismatches the recalibration's linear step does not take up. Costs the baseline, the recalibration (about 12 runs)
and one run per case.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path


def truth_error(folder: Path, workers: int = 2) -> dict | str:
    """The truth's and the fit's error ratios over the recalibrated null's for the case kept in *folder*, or why
    there is nothing to compare."""
    from concurrent.futures import ProcessPoolExecutor

    import numpy as np

    from railcosim.measure.compare import load_measurements, run_comparisons
    from railcosim.measure.diagnose import _cells_job
    from railcosim.measure.fits import _target, cells_of
    from railcosim.measure.recalibrate import recalibrate
    from railcosim.scenario.effects import present_values, with_effects
    from railcosim.scenario.files import load_scenario

    summary = json.loads((folder / "diagnosis" / "summary.json").read_text())
    name = summary["claimed"]
    if not name:
        return "nothing was claimed"
    truth = present_values(name, load_scenario(folder / "truth.toml").data)
    if truth is None:
        return f"the truth has no {name}, which was claimed"
    scenario, sensor_map, measurements = load_measurements(load_scenario(folder / "model.toml"),
                                                           sorted(folder.glob("record_*.csv")))
    baseline = run_comparisons(scenario, sensor_map, measurements)
    target = _target(scenario, sensor_map, measurements, baseline)
    whole, blocks = cells_of(target, [c.simulated for c in baseline])
    with ProcessPoolExecutor(max_workers=workers) as pool:
        rec = recalibrate(scenario, whole, blocks,
                          lambda models: list(pool.map(_cells_job, [(m, target) for m in models])),
                          sensors=target.sensors())
        (truth_whole, _), = pool.map(_cells_job, [(with_effects(scenario, {name: truth}), target)])
    null = rec.linear.absorb(whole)[0]
    fit = next(c for c in summary["ranking"] if c["name"] == name)
    return {"case": folder.name, "effect": name, "truth": truth,
            "truth_ratio": math.sqrt(float(np.sum(rec.linear.absorb(truth_whole)[0] ** 2)) / float(np.sum(null ** 2))),
            "fit_ratio": fit["error_ratio"], "fitted": fit["values"]}


def main() -> int:
    p = argparse.ArgumentParser(prog="benchmarks/truth_error.py", description=__doc__.splitlines()[0])
    p.add_argument("folders", nargs="+", type=Path, help="cases kept by benchmarks/hidden_effects.py --keep")
    p.add_argument("--workers", type=int, default=2, help="processes for the recalibration's runs (default 2)")
    args = p.parse_args()
    print("| case | effect | the truth's error ratio | the fit's |\n|---|---|---|---|")
    for folder in args.folders:
        r = truth_error(folder, args.workers)
        if isinstance(r, str):
            print(f"| {folder.name} | - | {r} | - |", flush=True)
        else:
            print(f"| {r['case']} | {r['effect']} | {r['truth_ratio']:.3f} | {r['fit_ratio']:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
