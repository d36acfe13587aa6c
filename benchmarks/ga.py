"""Wall time of the GA on the flagship: python benchmarks/ga.py [--generations 400] [--workers 1 2] [--dask]

Each run starts from an empty fitness cache (in a temporary folder), so the figure is that of a first run; it
reports the wall time, the simulations run, the fitness requests, the cache hit rate, and the rounds: a generation
with n simulations on w workers takes ceil(n / w) simulation times, as the next generation needs this one's fitness.
The goal: the full 400 x 6 GA in at most 6 minutes with 2 workers on a 2-core machine (an earlier one, 15
minutes, is met; docs/benchmarks.md).

Beside the wall time, what bounds it (from the run's own evaluations, in its checkpoint): the median evaluation
in its worker, the median of their stepping loops alone (the C kernel stepping the car), and the **floor**: the
rounds times that loop, what the run would take were everything but the loop free (the evaluation's set-up and
summary, the pool's traffic, the GA itself). A goal below the floor takes faster units, not a better harness;
the last column gives the loop that the goal needs at the run's own rounds.

``--dask``: each worker count also on a Dask LocalCluster of that many single-threaded worker processes on this
machine (``optimize --scheduler``), against the command's own local processes (``--workers``). The cluster is
started before the command and closed after it, outside the wall time: a user's cluster is up before a GA."""

from __future__ import annotations

import argparse
import math
import os
import statistics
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
    p.add_argument("--goal-min", type=float, default=6.0, help="the wall time asked (min), for the last column")
    p.add_argument("--dask", action="store_true", help="each worker count also on a Dask LocalCluster")
    args = p.parse_args()
    print("| workers | on | generations | wall (min) | simulations | requests | cache hit rate | rounds | "
          "wall per round (s) | evaluation, median (s) | its loop, median (s) | floor: rounds x loop (min) | "
          f"loop for {args.goal_min:g} min (s) | best Wz | best set |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for w in args.workers:
        for on in ("local processes", "Dask LocalCluster") if args.dask else ("local processes",):
            with tempfile.TemporaryDirectory() as tmp:
                wall, s, evaluations = run_ga(args, w, on != "local processes", Path(tmp))
            b = s["best_set"]
            rounds = sum(math.ceil(g["simulated"] / w) for g in s["generations"])
            whole = statistics.median(e["seconds"] for e in evaluations)
            loop = statistics.median(e["stepping_s"] for e in evaluations)
            print(f"| {w} | {on} | {args.generations} | {wall / 60:.1f} | {s['simulations_run']} | "
                  f"{s['fitness_requests']} | {s['cache_hit_rate']:.0%} | {rounds} | {wall / max(rounds, 1):.2f} | "
                  f"{whole:.2f} | {loop:.2f} | {rounds * loop / 60:.1f} | {args.goal_min * 60 / max(rounds, 1):.2f} | "
                  f"{s['best_wz']:.4f} | {b['diameter_mm']:.1f} mm, {b['length_cm'] / 100:.2f} m, "
                  f"{b['volume_l']:.1f} L |", flush=True)
    return 0


def run_ga(args, workers: int, dask: bool, tmp: Path) -> tuple[float, dict, list[dict]]:
    """One `railcosim optimize` from an empty build folder and cache: its wall time (s), its summary, and the
    results of the evaluations it ran (each once; from its checkpoint's history)."""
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
    history = json.loads((tmp / "ga" / "checkpoint.json").read_text())["state"]["history"]
    # a genome's result stays in every later generation's results: each once, by genome (a failed one has no times)
    ran = {g: r for h in history for g, r in h["results"].items() if r.get("simulated") and "stepping_s" in r}
    return wall, json.loads((tmp / "ga" / "summary.json").read_text()), list(ran.values())


if __name__ == "__main__":
    sys.exit(main())
