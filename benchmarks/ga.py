"""Wall time of the GA on the flagship: python benchmarks/ga.py [--generations 400] [--workers 1 2]

Each run starts from an empty fitness cache (in a temporary folder), so the figure is that of a first run; it
reports the wall time, the simulations run, the fitness requests, the cache hit rate, and the rounds: a generation
with n simulations on w workers takes ceil(n / w) simulation times, as the next generation needs this one's fitness.
The issue's goal: the full 400 x 6 GA under 15 minutes with 2 workers on a 2-core machine."""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    p = argparse.ArgumentParser(prog="benchmarks/ga.py", description=__doc__.splitlines()[0])
    p.add_argument("--generations", type=int, default=400)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--scenario", default=str(ROOT / "scenarios" / "straight-80kmh.toml"))
    args = p.parse_args()
    print("| workers | generations | wall (min) | simulations | requests | cache hit rate | rounds | wall per round (s) "
          "| best Wz | best set |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for w in args.workers:
        with tempfile.TemporaryDirectory() as tmp:
            env = {**os.environ, "RAILCOSIM_BUILD": str(Path(tmp) / "build")}
            started = time.perf_counter()
            subprocess.run([sys.executable, "-m", "railcosim.cli", "optimize", args.scenario, "--out",
                            str(Path(tmp) / "ga"), "--generations", str(args.generations), "--workers", str(w),
                            "--quiet"], env=env, check=True, capture_output=True)
            wall = time.perf_counter() - started
            import json

            s = json.loads((Path(tmp) / "ga" / "summary.json").read_text())
        b = s["best_set"]
        rounds = sum(math.ceil(g["simulated"] / w) for g in s["generations"])
        print(f"| {w} | {args.generations} | {wall / 60:.1f} | {s['simulations_run']} | {s['fitness_requests']} | "
              f"{s['cache_hit_rate']:.0%} | {rounds} | {wall / max(rounds, 1):.2f} | {s['best_wz']:.4f} | "
              f"{b['diameter_mm']:.1f} mm, {b['length_cm'] / 100:.2f} m, {b['volume_l']:.1f} L |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
