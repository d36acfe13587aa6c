"""The landscape the GA searches, on the flagship: Wz over a grid of (pipe diameter, pipe length, reservoir
volume). python docs/make_ga_sweep.py [WORKERS]  (uses and fills the fitness cache, like railcosim optimize)."""

from __future__ import annotations

import itertools
import json
import sys

from railcosim.optimization.evaluation import Evaluator, FitnessCache, context_key
from railcosim.optimization.genome import decode, encode
from railcosim.common.paths import build_dir, scenarios_dir

SCENARIO = scenarios_dir() / "straight-80kmh.toml"
GRID = {"d": (20, 40, 60, 80), "l": (40, 220, 450, 800), "v": (10, 40, 100, 200)}

if __name__ == "__main__":
    workers = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    cache = FitnessCache(build_dir() / "cache" / "fitness.sqlite", context_key(SCENARIO, []))
    genomes = sorted({encode(d, l, v) for d, l, v in itertools.product(*GRID.values())})
    with Evaluator(SCENARIO, [], cache, workers) as evaluate:
        results = evaluate(genomes)
    rows = sorted(((results[g]["wz"], g) for g in genomes if "wz" in results[g]))
    print("| Wz | d (mm) | l (m) | V (L) |")
    print("|---|---|---|---|")
    for wz, g in rows[:8] + rows[-3:]:
        s = decode(g)
        print(f"| {wz:.3f} | {s.diameter_mm:.1f} | {s.length_cm / 100:.2f} | {s.volume_l:.0f} |")
    json.dump({g: results[g] for g in genomes}, open(build_dir() / "cache" / "ga_sweep.json", "w"), indent=1)
