"""Wall time of the model against a measurement: railcosim compare and railcosim diagnose on the shipped record.

    python benchmarks/diagnose.py [--repeat 1] [--workers 1 2] [--out FILE]

Times `compare` (two simulations: the record's, and nothing else) and a full `diagnose` (the baseline, the
recalibrated null, then every effect of the catalogue refitted, FIT_EVALUATIONS runs each at most) with 1 and 2
worker processes, and with --nominal (no recalibration) on the most workers, on
data/measurements/ride-test-80kmh.csv (20 s at 80 km/h, 7 channels).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "measured-80kmh.toml"
RECORD = ROOT / "data" / "measurements" / "ride-test-80kmh.csv"


def compare_seconds() -> float:
    from railcosim.measure.compare import compare_scenario
    from railcosim.scenario.files import load_scenario

    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        compare_scenario(load_scenario(SCENARIO), [RECORD], Path(out) / "c", show_progress=False)
        return time.perf_counter() - t0


def diagnose_seconds(workers: int, recalibration: bool = True) -> tuple[float, int, int]:
    """Wall time, the candidates' simulations, the recalibration's."""
    from railcosim.measure.diagnose import diagnose_scenario
    from railcosim.scenario.files import load_scenario

    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        s = diagnose_scenario(load_scenario(SCENARIO), [RECORD], Path(out) / "d", workers=workers,
                              show_progress=False, recalibration=recalibration)
        return (time.perf_counter() - t0, sum(c["evaluations"] for c in s["ranking"]),
                s["recalibration"]["evaluations"] if s["recalibration"] else 0)


def main() -> int:
    from railcosim.scenario.effects import CATALOGUE

    p = argparse.ArgumentParser(prog="benchmarks/diagnose.py", description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--out", type=Path, help="also write the table as Markdown here")
    args = p.parse_args()
    rows = [("compare, the shipped record (20 s at 80 km/h)",
             f"{statistics.median(compare_seconds() for _ in range(args.repeat)):.1f} s")]
    for w, recalibration in [(w, True) for w in args.workers] + [(max(args.workers), False)]:
        runs = [diagnose_seconds(w, recalibration) for _ in range(args.repeat)]
        rows.append((f"diagnose{'' if recalibration else ' --nominal'}, {len(CATALOGUE)} candidates, {w} worker"
                     f"{'s' if w > 1 else ''}", f"{statistics.median(r[0] for r in runs):.0f} s ({runs[0][1]} refit "
                     f"simulations" + (f", {runs[0][2]} for the recalibration)" if recalibration else ")")))
    machine = f"{platform.processor() or platform.machine()}, {platform.system()} {platform.release()}, " \
              f"Python {platform.python_version()}, median of {args.repeat}"
    text = "\n".join([f"Machine: {machine}", "", "| figure | value |", "|---|---|"]
                     + [f"| {a} | {b} |" for a, b in rows]) + "\n"
    print(text, end="")
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
