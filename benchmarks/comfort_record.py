"""How short a comfort record keeps the GA's fitness: python benchmarks/comfort_record.py [--durations ...]

The GA's fitness is the flagship's Wz (``wz_vertical_mean``) over its record after the settling. This study runs
air suspension sets across the GA's range (the paper's and the corners of the search box) at several record
lengths, the settling kept, and prints for each length the largest relative change of Wz against the full record
and whether the sets keep their order. A shorter record is a faster GA only if it keeps Wz to 1 % and the order
of the sets (docs/benchmarks.md, the GA).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

# (pipe diameter mm, pipe length m, reservoir volume L): the paper's normal set, the GA's best, and the box's ends
SETS = [(40.0, 2.2, 40.0), (80.0, 1.78, 200.0), (20.0, 0.4, 10.0), (80.0, 8.0, 10.0), (20.0, 8.0, 200.0),
        (50.0, 1.0, 100.0)]


def wz(diameter_mm: float, length_m: float, volume_l: float, duration_s: float) -> float:
    from railcosim.scenario.files import load_scenario
    from railcosim.vehicle.simulate import run_scenario

    sets = [f"air_spring.pipeDiameter={diameter_mm / 1e3!r}", f"air_spring.pipeLength={length_m!r}",
            f"air_spring.reservoirVolume={volume_l / 1e3!r}", f"simulation.duration_s={duration_s!r}"]
    with tempfile.TemporaryDirectory() as out:
        return run_scenario(load_scenario(ROOT / "scenarios" / "straight-80kmh.toml", sets), out,
                            show_progress=False, artifacts=False)["wz_vertical_mean"]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--durations", type=float, nargs="+", default=[35.0, 30.0, 25.0, 20.0, 15.0],
                   help="run lengths in s, the settling included; the first is the reference (default the "
                        "flagship's 35 s)")
    args = p.parse_args(argv)
    table = {d: [wz(*s, d) for s in SETS] for d in args.durations}
    ref = table[args.durations[0]]
    order = sorted(range(len(SETS)), key=lambda k: ref[k])
    rows = []
    for d, values in table.items():
        change = max(abs(v / r - 1) for v, r in zip(values, ref))
        rows.append({"duration_s": d, "wz": values, "largest_relative_change": change,
                     "same_order": sorted(range(len(SETS)), key=lambda k: values[k]) == order})
    print(json.dumps({"sets_mm_m_l": SETS, "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
