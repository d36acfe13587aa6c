"""Benchmarks of the flagship run: python benchmarks/run.py [--repeat N] [--out docs/benchmarks.md]

Each figure is the median of N runs (default 3), all measured side by side in this run on this machine:

- the flagship scenario's real-time factor (simulated seconds per wall second of the co-simulation loop), with the
  master's C kernel and with its Python loop;
- the master's overhead per unit call: the flagship's loop time against the time of the same units' fmi2DoStep
  calls alone (a raw ctypes loop of the same calls, no exchange), and the cost of one call through fmpy's
  FMU2Slave and through fmpy.simulate_fmu for comparison;
- the units stepped alone, each, per macro step (their sum is the floor a co-simulation of these units has);
- peak memory (resident set size) of a flagship run;
- how the cost grows with the simulated duration (the flagship at 10, 20, 40 s) and with the number of units (N air
  springs under the master, N = 1 ... 32);
- the wheel-rail contact three ways, calls per second and error against the search: the contact search, the
  table the unit uses, the paper's neural net (railcosim.contact.report);
- the rig sweep of the reservoir volume (the paper's Fig. 21, 7 volumes x 24 frequencies);
- GA evaluations per second with 1 and 2 local workers (six flagship evaluations each, no cache).
``--quick`` leaves out the contact report and the GA evaluations (the slow parts).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def median_of(fn, repeat: int) -> float:
    return statistics.median(fn() for _ in range(repeat))


def flagship_loop(use_kernel: bool, duration: float = 20.0, monolithic: int | None = None) -> tuple:
    """(co-simulation loop seconds, simulated seconds, seconds inside fmi2DoStep, stepping seconds, Wz vertical)
    of the flagship; with *monolithic*, the monolithic reference with that many RK4 steps per macro step."""
    from railcosim import master as master_module
    from railcosim.scenario import load_scenario
    from railcosim.simulate import run_scenario

    original = master_module.Master.__init__

    def patched(self, *a, **k):
        k["use_kernel"] = use_kernel
        original(self, *a, **k)

    master_module.Master.__init__ = patched
    try:
        with tempfile.TemporaryDirectory() as out:
            s = run_scenario(load_scenario(ROOT / "scenarios" / "straight-80kmh.toml",
                                           [f"simulation.duration_s={duration}", "simulation.settle_s=5.0"]),
                             out, show_progress=False, monolithic_substeps=monolithic)
    finally:
        master_module.Master.__init__ = original
    return s["cosimulation_s"], s["simulated_s"], s["units_s"], s["stepping_s"], s["wz_vertical_mean"]


UNITS = [("Carbody", 1, {"front.f[3]": 162561.0, "rear.f[3]": 162561.0}),
         ("Bogie", 2, {"airSpring[1].f[3]": 81269.025, "airSpring[2].f[3]": 81269.025}),
         ("AirSpring", 4, {}),
         ("TrackContact", 4, {"primary.f[3]": -95206.0})]


def raw_unit_steps(n: int = 5000, h: float = 1e-3) -> dict[str, float]:
    """Seconds per fmi2DoStep of each unit at the flagship's integrator step, called through ctypes with nothing
    else in the loop."""
    from railcosim.build import ensure_unit
    from railcosim.units import Unit

    from railcosim.scenario import load_scenario

    flagship = load_scenario(ROOT / "scenarios" / "straight-80kmh.toml")
    tables = {"Carbody": "carbody", "Bogie": "bogie", "AirSpring": "air_spring", "TrackContact": "track_contact"}
    out = {}
    for name, _, inputs in UNITS:
        step = flagship.get(f"{tables[name]}", {}).get("integrator.stepSize")  # the flagship's step of the unit
        with Unit.open(ensure_unit(name)) as u:
            u.initialize({"integrator.stepSize": step} if step else None, inputs=inputs)
            step, comp = u._dll.fmi2DoStep, u.slave.component
            t0 = time.perf_counter()
            t = 0.0
            for _ in range(n):
                step(comp, t, h, 1)
                t += h
            out[name] = (time.perf_counter() - t0) / n
    return out


def call_costs(n: int = 20000) -> dict[str, float]:
    """Seconds per call of a cheap FMI function (fmi2GetReal of one value) three ways, and fmpy.simulate_fmu per step."""
    from fmpy import simulate_fmu
    from fmpy.fmi2 import fmi2Real, fmi2ValueReference

    from railcosim.build import ensure_unit
    from railcosim.units import Unit

    fmu = ensure_unit("Carbody")
    with Unit.open(fmu) as u:
        u.initialize()
        vr, val = (fmi2ValueReference * 1)(u.variable("r[3]").valueReference), (fmi2Real * 1)()
        raw = u._dll.fmi2GetReal
        comp = u.slave.component
        t0 = time.perf_counter()
        for _ in range(n):
            raw(comp, vr, 1, val)
        raw_s = (time.perf_counter() - t0) / n
        t0 = time.perf_counter()
        for _ in range(n):
            u.slave.getReal([vr[0]])
        fmpy_s = (time.perf_counter() - t0) / n
    steps = 20000
    t0 = time.perf_counter()
    simulate_fmu(str(fmu), stop_time=steps * 1e-3, step_size=1e-3, output_interval=1e-3)
    sim_s = (time.perf_counter() - t0) / steps
    return {"raw ctypes fmi2GetReal": raw_s, "fmpy FMU2Slave.getReal": fmpy_s, "fmpy.simulate_fmu, per step": sim_s}


def duration_scaling(durations=(10.0, 20.0, 40.0)) -> dict[float, float]:
    """Stepping seconds of the flagship against its simulated duration."""
    return {d: flagship_loop(True, duration=d)[3] for d in durations}


def unit_count_scaling(counts=(1, 2, 4, 8, 16, 32), duration: float = 2.0) -> dict[int, float]:
    """Seconds per macro step (1 ms) of N unconnected air springs under the master (C kernel)."""
    from railcosim.build import ensure_unit
    from railcosim.master import Component, Master, System

    fmu = ensure_unit("AirSpring")
    out = {}
    for n in counts:
        system = System(components=[Component(f"a{k}", fmu, {}) for k in range(n)], connections=[])
        result = Master(system, 1e-3, record=[]).run(duration)
        out[n] = result.loop_s / (duration / 1e-3)
    return out


def contact_three_ways() -> dict:
    """Calls per second and errors of the contact search, the table and the neural net (about 2 minutes)."""
    from railcosim.contact import report

    r = report()
    rates = r["rates_per_second"]
    table_err = r["table"]["contact"]["left"]["s_w"]["rms"]
    net_err = r["nets"]["phases"]["errors"]["contact"]["s_w"]["rms"]
    return {"search": (rates["search_per_call"], rates["search_vectorised"], 0.0),
            "table": (rates["table_per_call"], rates["table_vectorised"], table_err),
            "net": (rates["net_per_call"], rates["net_vectorised"], net_err)}


def rig_sweep_seconds() -> float:
    from railcosim.paths import scenarios_dir
    from railcosim.rig import run_rig_scenario
    from railcosim.scenario import load_scenario

    with tempfile.TemporaryDirectory() as out:
        return run_rig_scenario(load_scenario(scenarios_dir() / "airspring-reservoir-volume.toml"), out,
                                show_progress=False)["wall_s"]


def ga_evaluations_per_second(workers: int, n: int = 6) -> float:
    """Flagship GA evaluations per second on *workers* local processes (distinct sets, no cache)."""
    from railcosim.evaluation import Evaluator
    from railcosim.genome import encode

    genomes = [encode(20 + 12 * k, 40 + 150 * k, 10 + 35 * k) for k in range(n)]
    with Evaluator(ROOT / "scenarios" / "straight-80kmh.toml", [], cache=None, workers=workers) as evaluate:
        evaluate([encode(40, 220, 40)] * workers if workers > 1 else [encode(40, 220, 40)])  # start the workers
        t0 = time.perf_counter()
        results = evaluate(genomes)
        seconds = time.perf_counter() - t0
    failed = [g for g, r in results.items() if "error" in r]
    if failed:
        raise RuntimeError(f"GA evaluations failed: {failed}")
    return n / seconds


def peak_memory_mb() -> float:
    code = ("import resource, tempfile; from railcosim.scenario import load_scenario; "
            "from railcosim.simulate import run_scenario; "
            f"run_scenario(load_scenario(r'{ROOT / 'scenarios' / 'straight-80kmh.toml'}'), tempfile.mkdtemp(), False); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return int(out.stdout.strip().splitlines()[-1]) / 1024


def main() -> int:
    p = argparse.ArgumentParser(prog="benchmarks/run.py", description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--out", type=Path, help="also write the table as Markdown here")
    p.add_argument("--quick", action="store_true", help="without the contact report and the GA evaluations")
    args = p.parse_args()

    kernel = [flagship_loop(True) for _ in range(args.repeat)]
    python = [flagship_loop(False) for _ in range(args.repeat)]
    mono = [flagship_loop(True, monolithic=5) for _ in range(args.repeat)]
    mono_step = statistics.median(x[3] for x in mono)
    kernel_step = statistics.median(x[3] for x in kernel)
    k_s, sim = statistics.median(x[0] for x in kernel), kernel[0][1]
    in_units = statistics.median(x[2] for x in kernel)
    p_s = statistics.median(x[0] for x in python)
    raw = {name: statistics.median(r[name] for r in [raw_unit_steps() for _ in range(args.repeat)])
           for name, _, _ in UNITS}
    floor = sum(raw[name] * count for name, count, _ in UNITS)  # s per macro step of 1 ms
    steps = sim / 1e-3
    calls = sum(count for _, count, _ in UNITS) * steps
    costs = {k: statistics.median(c[k] for c in [call_costs() for _ in range(args.repeat)])
             for k in call_costs(2000)}
    memory = peak_memory_mb()
    by_duration = [duration_scaling() for _ in range(args.repeat)]
    by_duration = {d: statistics.median(r[d] for r in by_duration) for d in by_duration[0]}
    by_units = [unit_count_scaling() for _ in range(args.repeat)]
    by_units = {n: statistics.median(r[n] for r in by_units) for n in by_units[0]}
    rig_s = median_of(rig_sweep_seconds, args.repeat)
    rows_more = [
        *((f"flagship stepping loop, {d:g} s simulated", f"{s:.2f} s ({s / d * 1e3:.1f} ms per simulated s)")
          for d, s in by_duration.items()),
        *((f"{n} air spring{'s' if n > 1 else ''} under the master, per macro step",
           f"{s * 1e6:.1f} us ({s / n * 1e6:.2f} us per unit)") for n, s in by_units.items()),
        ("rig sweep of the reservoir volume (Fig. 21: 7 volumes x 24 frequencies)", f"{rig_s:.1f} s"),
    ]
    if not args.quick:
        runs = [contact_three_ways() for _ in range(args.repeat)]  # seeded: the rates vary, the errors do not
        contact = {k: tuple(statistics.median(r[k][i] for r in runs) for i in range(3)) for k in runs[0]}
        rows_more += [(f"contact {k}: calls per second, one pose / vectorised; rms s_w error against the search",
                       f"{a:,.0f} / {b:,.0f}; {e * 1e3:.3f} mm") for k, (a, b, e) in contact.items()]
        ga = {w: median_of(lambda: ga_evaluations_per_second(w), args.repeat) for w in (1, 2)}
        rows_more += [(f"GA evaluations per second, {w} worker{'s' if w > 1 else ''} (flagship, 35 s each)",
                       f"{v:.2f} /s ({1 / v:.2f} s each)") for w, v in ga.items()]
    rows = [
        ("flagship real-time factor, stepping loop, C kernel (goal: at least 10)", f"{sim / kernel_step:.1f} x"),
        ("flagship real-time factor, with the master's set-up (units, initialisation, track)", f"{sim / k_s:.1f} x"),
        ("flagship real-time factor, Python loop, with set-up", f"{sim / p_s:.1f} x"),
        ("monolithic reference (one RK4 at 0.2 ms over all states), stepping loop", f"{mono_step:.2f} s"),
        ("co-simulation stepping loop (C kernel)", f"{kernel_step:.2f} s"),
        ("ratio co-simulation / monolithic (goal: at most 2)", f"{kernel_step / mono_step:.2f}"),
        ("Wz vertical, co-simulation against monolithic", f"{kernel[0][4]:.4f} against {mono[0][4]:.4f}"),
        ("flagship loop per macro step, C kernel", f"{k_s / steps * 1e6:.0f} us"),
        ("of which inside the units' fmi2DoStep (timed in the kernel)", f"{in_units / steps * 1e6:.0f} us"),
        ("master overhead per unit call, C kernel: (loop - inside units) / calls",
         f"{(k_s - in_units) / calls * 1e6:.2f} us"),
        ("master overhead per unit call, Python loop: (loop - inside units) / calls",
         f"{(p_s - in_units) / calls * 1e6:.2f} us"),
        ("units' fmi2DoStep at rest, alone, per 1 ms macro step (raw ctypes loop)", f"{floor * 1e6:.0f} us"),
        *((f"one {k}", f"{v * 1e6:.2f} us") for k, v in costs.items()),
        *((f"{name} fmi2DoStep of 1 ms ({count} in the car)", f"{raw[name] * 1e6:.1f} us")
          for name, count, _ in UNITS),
        ("peak memory of a flagship run (35 s)", f"{memory:.0f} MB"),
        *rows_more,
    ]
    machine = f"{platform.processor() or platform.machine()}, {platform.system()} {platform.release()}, " \
              f"Python {platform.python_version()}, median of {args.repeat}"
    lines = [f"Machine: {machine}", "", "| figure | value |", "|---|---|"] + [f"| {a} | {b} |" for a, b in rows]
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(args.out.read_text().split("<!-- results -->")[0] + "<!-- results -->\n\n" + text + "\n"
                            if args.out.exists() and "<!-- results -->" in args.out.read_text() else text + "\n")
    print(json.dumps({"realtime_factor_kernel": sim / k_s, "realtime_factor_python": sim / p_s}), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
