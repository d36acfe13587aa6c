"""What the watch over a run costs (docs/hardening.md, "A unit cannot take the run down"):
python benchmarks/supervise.py [--repeat N]

- per unit call: the master's C kernel with its call record (written before and after every call into a unit, for
  the supervising process) against the kernel without it (cosim/kernel.c (master_kernel.c) as it was before the record, from git),
  on the flagship's stepping loop, side by side in this run;
- per run: `railcosim simulate` of the flagship as a command, supervised (the work in a child process that the
  command watches) against RAILCOSIM_SUPERVISE=0 (in process).
Each figure is the median of N repeats (default 5), alternating the two variants.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEFORE = "4975f36"  # the last commit whose kernel had no call record
SHORT = ["--set", "simulation.duration_s=10.0", "--set", "simulation.settle_s=5.0"]


def kernel(source: str, folder: Path):
    """A Kernel compiled from the C *source* text (same flags as railcosim.cosim.kernel)."""
    from railcosim.cosim.kernel import Kernel

    src, lib = folder / "kernel.c", folder / f"kernel-{abs(hash(source))}.so"
    src.write_text(source)
    subprocess.run(["cc", "-O3", "-std=c99", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC", str(src), "-o",
                    str(lib)], check=True)
    return Kernel(ctypes.CDLL(str(lib)))


def stepping_per_call(k, duration: float = 20.0) -> float:
    """Seconds of the flagship's stepping loop per unit call (11 units, one doStep each per macro step)."""
    from railcosim.cosim.kernel import Kernel
    from railcosim.scenario.files import load_scenario
    from railcosim.vehicle.simulate import run_scenario

    Kernel._loaded = k
    with tempfile.TemporaryDirectory() as out:
        s = run_scenario(load_scenario(ROOT / "scenarios" / "straight-80kmh.toml",
                                       [f"simulation.duration_s={duration}", "simulation.settle_s=5.0"]),
                         Path(out) / "run", show_progress=False, artifacts=False)
    steps = duration / 1e-3
    return (s["stepping_s"] - s["units_s"]) / (steps * 11), s["stepping_s"] / steps


def command_seconds(supervised: bool) -> float:
    env = {**os.environ, "RAILCOSIM_SUPERVISE": "1" if supervised else "0"}
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        subprocess.run([sys.executable, "-m", "railcosim.cli", "simulate",
                        str(ROOT / "scenarios" / "straight-80kmh.toml"), "--out", str(Path(out) / "run"), "--quiet",
                        *SHORT], check=True, env=env, capture_output=True)
        return time.perf_counter() - started


def main() -> int:
    p = argparse.ArgumentParser(prog="benchmarks/supervise.py", description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args()
    old_source = subprocess.run(["git", "-C", str(ROOT), "show", f"{BEFORE}:src/railcosim/master_kernel.c"],
                                capture_output=True, text=True, check=True).stdout
    new_source = (ROOT / "src" / "railcosim" / "cosim" / "kernel.c").read_text()
    with tempfile.TemporaryDirectory() as tmp:
        kernels = {"without the call record": kernel(old_source, Path(tmp)),
                   "with the call record": kernel(new_source, Path(tmp))}
        per_call = {name: [] for name in kernels}
        per_step = {name: [] for name in kernels}
        for _ in range(args.repeat):
            for name, k in kernels.items():
                c, s = stepping_per_call(k)
                per_call[name].append(c)
                per_step[name].append(s)
    runs = {"in process (RAILCOSIM_SUPERVISE=0)": [], "supervised (the default)": []}
    for _ in range(args.repeat):
        runs["in process (RAILCOSIM_SUPERVISE=0)"].append(command_seconds(False))
        runs["supervised (the default)"].append(command_seconds(True))
    print("| master kernel | master's own cost per unit call (us) | stepping per macro step (us) |")
    print("|---|---|---|")
    for name in kernels:
        print(f"| {name} | {statistics.median(per_call[name]) * 1e6:.3f} | "
              f"{statistics.median(per_step[name]) * 1e6:.1f} |")
    print()
    print("| `railcosim simulate`, flagship, 10 s simulated | wall time (s) |")
    print("|---|---|")
    for name, times in runs.items():
        print(f"| {name} | {statistics.median(times):.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
