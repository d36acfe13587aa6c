"""Regenerate the tables of docs/vehicle_results.md: python docs/make_vehicle_tables.py [OUT_DIR]

Runs the flagship scenario with each air suspension set of the paper's Table 10, the engineering set and the GA
optimum, the study of the units' own integrator steps and the macro-step study; prints Markdown tables.
``--steps-only``: the two step studies alone."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from railcosim.cosim.master import SimulationError
from railcosim.common.paths import scenarios_dir
from railcosim.scenario.files import load_scenario
from railcosim.vehicle.simulate import run_scenario
from railcosim.fmi.units import UnitError
from railcosim.vehicle.simulate import read_timeseries

FLAGSHIP = scenarios_dir() / "straight-80kmh.toml"
# (label, pipe diameter mm, pipe length m, reservoir volume L, the paper's Wz)
SETS = [
    ("Table 10, 1 (normal set)", 40, 2.20, 40, 3.131),
    ("Table 10, 2", 68, 6.48, 55, 3.003),
    ("Table 10, 3", 20, 2.00, 80, 3.111),
    ("Table 10, 4", 56, 3.44, 30, 3.236),
    ("Table 10, 5", 32, 1.92, 48, 3.059),
    ("Table 10, 6", 80, 0.40, 10, 3.484),
    ("engineering set", 30, 3.20, 100, 3.131 * 0.9),
    ("GA optimum", 44.8, 6.504, 176.1, 2.517),
]


def run(out: Path, overrides: list[str]) -> dict:
    return run_scenario(load_scenario(FLAGSHIP, overrides), out, show_progress=False)


def table10(out: Path) -> None:
    rows = []
    for label, d, l, v, paper in SETS:
        s = run(out / label.replace(" ", "_").replace(",", ""), [
            f"air_spring.pipeDiameter={d * 1e-3!r}", f"air_spring.pipeLength={l!r}",
            f"air_spring.reservoirVolume={v * 1e-3!r}"])
        rows.append((label, d, l, v, paper, s["wz_vertical_mean"], s["wz_lateral_mean"]))
        print(f"  {label}: {s['wz_vertical_mean']:.3f}", file=sys.stderr)
    print("| set | d (mm) | l (m) | V (L) | paper Wz | model Wz vertical | model / paper | model Wz lateral |")
    print("|---|---|---|---|---|---|---|---|")
    for label, d, l, v, paper, wz, wzl in rows:
        print(f"| {label} | {d:g} | {l:g} | {v:g} | {paper:.3f} | {wz:.3f} | {wz / paper:.3f} | {wzl:.3f} |")
    paper = [r[4] for r in rows[:6]]
    model = [r[5] for r in rows[:6]]
    rho = spearmanr(paper, model).statistic
    print(f"\nSpearman rank correlation over the six Table 10 sets: {rho:.2f}")
    allp, allm = [r[4] for r in rows], [r[5] for r in rows]
    print(f"over all eight: {spearmanr(allp, allm).statistic:.2f}")


# (scenario table, the unit's name in the text, steps tried in s); the finest is the reference
INTEGRATOR_STEPS = [("track_contact", "TrackContact", (0.1e-3, 0.2e-3, 0.25e-3, 0.5e-3, 1e-3)),
                    ("bogie", "Bogie", (0.25e-3, 0.5e-3, 1e-3)),
                    ("air_spring", "AirSpring", (0.05e-3, 0.1e-3, 0.5e-3, 1e-3))]


def integrator_steps(out: Path) -> None:
    """Error of Wz against each unit's own RK4 step, the other units at the flagship's steps, on the full run."""
    print("| unit | integrator step (ms) | Wz vertical | error vs finest | Wz lateral | error | stepping (s) |")
    print("|---|---|---|---|---|---|---|")
    for table, unit, steps in INTEGRATOR_STEPS:
        runs = []
        for h in steps:
            try:
                s = run(out / f"{unit}-{h * 1e3:g}", [f'{table}."integrator.stepSize"={h!r}'])
            except (SimulationError, UnitError) as e:
                print(f"| {unit} | {h * 1e3:g} | diverged: {str(e).splitlines()[0][:60]}... | | | | |")
                continue
            runs.append((h, s))
            print(f"  {unit} at {h * 1e3:g} ms: Wz {s['wz_vertical_mean']:.5f}", file=sys.stderr)
        ref = runs[0][1]
        for h, s in runs:
            ev = s["wz_vertical_mean"] / ref["wz_vertical_mean"] - 1
            el = s["wz_lateral_mean"] / ref["wz_lateral_mean"] - 1
            print(f"| {unit} | {h * 1e3:g} | {s['wz_vertical_mean']:.5f} | {ev:+.3%} | {s['wz_lateral_mean']:.5f} | "
                  f"{el:+.3%} | {s['stepping_s']:.2f} |")


def macro_step(out: Path) -> None:
    """Error against the macro step, with the run at 0.125 ms as the reference: Wz and the carbody PSD."""

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from railcosim.comfort.sperling import acceleration_psd

    steps = (0.125e-3, 0.25e-3, 0.5e-3, 1e-3, 2.5e-3)
    runs = {}
    for h in steps:
        folder = out / f"h{h * 1e3:g}"
        s = run(folder, [f"simulation.macro_step_s={h!r}", "simulation.duration_s=20.0"])
        a = read_timeseries(folder / "timeseries.csv")[0]["carbody.sensor[1].a[3]"][1000:]  # after the 5 s settling at 200 Hz
        runs[h] = (s, acceleration_psd(a, 200.0))
        print(f"  step {h * 1e3:g} ms: Wz {s['wz_vertical_mean']:.5f}, {s['wall_s']:.1f} s", file=sys.stderr)
    ref_s, (f, ref_p) = runs[steps[0]]
    band = (f >= 0.5) & (f <= 20)
    print("| macro step (ms) | Wz vertical | error vs 0.125 ms | Wz lateral | error | carbody PSD error (0.5-20 Hz) | wall (s) |")
    print("|---|---|---|---|---|---|---|")
    errs = []
    for h in steps:
        s, (_, p) = runs[h]
        ev = s["wz_vertical_mean"] / ref_s["wz_vertical_mean"] - 1
        el = s["wz_lateral_mean"] / ref_s["wz_lateral_mean"] - 1
        ep = float(np.sqrt(np.mean((np.log10(p[band]) - np.log10(ref_p[band])) ** 2)))
        if h != steps[0]:
            errs.append((h, abs(ev), ep))
        print(f"| {h * 1e3:g} | {s['wz_vertical_mean']:.4f} | {ev:+.3%} | {s['wz_lateral_mean']:.4f} | {el:+.3%} | "
              f"{ep:.4f} dec | {s['wall_s']:.1f} |")
    hs = np.array([e[0] for e in errs])
    ew = np.array([max(e[1], 1e-9) for e in errs])
    order = np.polyfit(np.log(hs), np.log(ew), 1)[0]
    print(f"\nobserved order of the Wz error: {order:.2f}")
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.loglog(hs * 1e3, ew * 100, "o-", label="|Wz error| (%)")
    ax.loglog(hs * 1e3, [e[2] * 100 for e in errs], "s--", label="carbody PSD rms log error (% of a decade)")
    ax.axhline(1.0, color="k", lw=0.8, ls=":", label="1 %")
    ax.set_xlabel("macro step (ms)")
    ax.set_ylabel("error against the 0.125 ms run")
    ax.set_title(f"Co-simulation error against macro step (order {order:.1f})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(Path(__file__).parent / "figures" / "macro_step.png", dpi=120)


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    out = Path(args[0]) if args else Path(tempfile.mkdtemp(prefix="railcosim-tables-"))
    if "--steps-only" not in sys.argv:
        table10(out)
        print()
    integrator_steps(out)
    print()
    macro_step(out)
