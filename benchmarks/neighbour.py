"""What one core's work costs the other's: python benchmarks/neighbour.py [--rounds 4]

The flagship's stepping loop (``stepping_s`` of a run in this process, warm, no files) runs pinned to one core,
while the machine's other core is, in turn:

- idle;
- spinning: a pure Python loop in a process pinned to it (work that shares nothing with the run: no memory, no
  files, no lock);
- reading the clock: the same loop calling time.time() (as timers and progress bars do);
- running the flagship too, in a process pinned to it (what two GA workers do).

The command's drawing of its figures beside the loop is not among them: it rasterises and compresses figures of
1-2 MB, and it slowed the pinned loop by 16 % where none of these did (docs/benchmarks.md, stop 37).

The four alternate within each round, so that the machine's drift falls on all four alike. Printed: every
round, then each case's median and its ratio to the idle one. On a machine whose two cores run independently the
ratios are 1; where they share a physical core (two hardware threads of one core, or virtual processors the host
places so), work beside the loop slows it, and parallel work gains less than the number of cores says.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "straight-80kmh.toml"

SPIN = "print('ready', flush=True)\nwhile True:\n    pass\n"
CLOCK = "import time\nprint('ready', flush=True)\nwhile True:\n    time.time()\n"
FLAGSHIP = f"""
from railcosim.scenario.files import load_scenario
from railcosim.vehicle.simulate import simulate_scenario
scenario = load_scenario({str(SCENARIO)!r})
simulate_scenario(scenario)
print('ready', flush=True)
while True:
    simulate_scenario(scenario)
"""


def loop_s(scenario) -> float:
    from railcosim.vehicle.simulate import simulate_scenario

    return simulate_scenario(scenario).summary["stepping_s"]


def neighbour(code: str, core: int) -> subprocess.Popen:
    """A process pinned to *core* running *code*, once it has said it is ready."""
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                         preexec_fn=lambda: os.sched_setaffinity(0, {core}))
    if p.stdout.readline().strip() != "ready":
        p.kill()
        raise SystemExit(f"the neighbour process on core {core} did not start (exit {p.wait()})")
    return p


def main() -> int:
    parser = argparse.ArgumentParser(prog="benchmarks/neighbour.py", description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=4, help="rounds of the four cases (default 4)")
    args = parser.parse_args()
    cores = sorted(os.sched_getaffinity(0))
    if len(cores) < 2:
        raise SystemExit(f"benchmarks/neighbour.py needs two cores; this process has {len(cores)}")
    here, there = cores[:2]
    os.sched_setaffinity(0, {here})
    from railcosim.scenario.files import load_scenario

    scenario = load_scenario(SCENARIO)
    # the units built, the wheel's flange angle kept and the evaluation's modules imported (this first run goes to
    # a child beside those imports, so its unpacked units and histories go with it: the next run sets them up
    # again); what is measured, the stepping loop, comes after the set-up either way
    loop_s(scenario)
    cases = {"idle": None, "spinning": SPIN, "reading the clock": CLOCK, "running the flagship": FLAGSHIP}
    times = {name: [] for name in cases}
    for k in range(args.rounds):
        order = list(cases) if k % 2 == 0 else list(cases)[::-1]
        for name in order:
            other = neighbour(cases[name], there) if cases[name] else None
            try:
                times[name].append(loop_s(scenario))
            finally:
                if other is not None:
                    other.kill()
                    other.wait()
        print(f"round {k + 1}: " + "; ".join(f"{name} {times[name][-1]:.3f} s" for name in cases), flush=True)
    idle = statistics.median(times["idle"])
    print(f"the flagship's stepping loop on core {here}, core {there}:")
    for name, ts in times.items():
        m = statistics.median(ts)
        print(f"  {name}: median {m:.3f} s ({min(ts):.3f}-{max(ts):.3f}), {m / idle:.2f} times the idle case")
    return 0


if __name__ == "__main__":
    sys.exit(main())
