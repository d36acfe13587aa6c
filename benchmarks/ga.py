"""Wall time of the GA on the flagship: python benchmarks/ga.py [--generations 400] [--workers 1 2] [--dask]

Each run starts from an empty fitness cache (in a temporary folder), so the figure is that of a first run; it
reports the wall time, the simulations run, the fitness requests, the cache hit rate, and the rounds: a generation
with n simulations on w workers takes ceil(n / w) simulation times, as the next generation needs this one's fitness.
The goal: the full 400 x 6 GA in at most 6 minutes with 2 workers on a 2-core machine (an earlier one, 15
minutes, is met; docs/benchmarks.md).

``--dask``: each worker count also on a Dask LocalCluster of that many single-threaded worker processes on this
machine (``optimize --scheduler``), against the command's own local processes (``--workers``). The cluster is
started before the command and closed after it, outside the wall time: a user's cluster is up before a GA."""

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
    p.add_argument("--dask", action="store_true", help="each worker count also on a Dask LocalCluster")
    args = p.parse_args()
    print("| workers | on | generations | wall (min) | simulations | requests | cache hit rate | rounds | "
          "wall per round (s) | best Wz | best set |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for w in args.workers:
        for on in ("local processes", "Dask LocalCluster") if args.dask else ("local processes",):
            with tempfile.TemporaryDirectory() as tmp:
                wall, s = run_ga(args, w, on != "local processes", Path(tmp))
            b = s["best_set"]
            rounds = sum(math.ceil(g["simulated"] / w) for g in s["generations"])
            print(f"| {w} | {on} | {args.generations} | {wall / 60:.1f} | {s['simulations_run']} | "
                  f"{s['fitness_requests']} | {s['cache_hit_rate']:.0%} | {rounds} | {wall / max(rounds, 1):.2f} | "
                  f"{s['best_wz']:.4f} | {b['diameter_mm']:.1f} mm, {b['length_cm'] / 100:.2f} m, "
                  f"{b['volume_l']:.1f} L |", flush=True)
    return 0


def run_ga(args, workers: int, dask: bool, tmp: Path) -> tuple[float, dict]:
    """One `railcosim optimize` from an empty build folder and cache: its wall time (s) and summary."""
    import json

    build = str(tmp / "build")
    command = [sys.executable, "-m", "railcosim.cli", "optimize", args.scenario, "--out", str(tmp / "ga"),
               "--generations", str(args.generations), "--quiet"]
    cluster, before = None, os.environ.get("RAILCOSIM_BUILD")
    try:
        if dask:
            from distributed import LocalCluster

            os.environ["RAILCOSIM_BUILD"] = build  # the cluster's worker processes inherit it
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
            command += ["--scheduler", cluster.scheduler_address]
        else:
            command += ["--workers", str(workers)]
        started = time.perf_counter()
        subprocess.run(command, env={**os.environ, "RAILCOSIM_BUILD": build}, check=True, capture_output=True)
        wall = time.perf_counter() - started
    finally:
        if cluster is not None:
            cluster.close()
        if before is None:
            os.environ.pop("RAILCOSIM_BUILD", None)
        else:
            os.environ["RAILCOSIM_BUILD"] = before
    return wall, json.loads((tmp / "ga" / "summary.json").read_text())


if __name__ == "__main__":
    sys.exit(main())
