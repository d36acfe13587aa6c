"""The contact unit's cost, today's against an earlier commit's: python benchmarks/contact_unit.py
[--against 484ac52] [--check REV] [--duration 10] [--repeat 5] [--side-by-side N] [--interleaved N] [--processes P]

Two measures, each for today's TrackContact and for the one built from the sources of --against (a git worktree of
that commit, built by that commit's own build.py):

- **derivatives on the flagship's states**: the flagship runs once with today's units, recording every Real of its
  four wheelsets at every macro step. A small C program compiled from each unit's own sources (its FMU's
  ``sources/``, with today's compiler flags) sets those values and calls the unit's ``unit_derivatives``, the work
  of one RK4 stage, for every recorded row; the figure is ns per call, the fastest of --repeat passes (what the
  machine can do, little touched by other load). Both units see the same states and inputs.
- **in the car**: the flagship run with each unit as its TrackContact (``run_scenario(..., fmus=...)``); the
  master's C kernel times each instance's fmi2DoStep and fmi2GetReal (a unit computes its outputs when they are
  read), and the figure is ms inside the four TrackContact instances per simulated second (the median of --repeat
  runs, interleaved). An older unit's car does not run the same motion (the physics differ), but the same car,
  track, steps and inputs.

``--side-by-side N``: the two C programs also run at the same time, one on each of the machine's first two cores,
in N pairs of runs with the cores swapped between the two runs of a pair; a pair's figure is the geometric mean of
its two ratios, in which a difference between the cores' speeds cancels; the median and quartiles over the pairs.
Both programs see the machine's state alike (a shared virtual machine's speed moves between runs by more than the
difference measured).

``--interleaved N``: the two units in one process, each built with the harness's work as a shared library (its own
sources and today's flags, as an FMU's binary is), loaded side by side; N rounds, each a pass over every state by
one unit and then by the other (the order alternating), less a pass that only copies the states in. A round's
figure is the ratio of its two passes, about 15 ms apart, so a change of the machine's speed slower than that
cancels. The rounds are spread over --processes such processes (15; where the loader places the two libraries
moves one against the other by up to a third in some processes, the same all through a process); the median and
quartiles over all rounds, each process's median and the median of those, and each unit's median and fastest ns
per call. One core, no other program.

``--check REV``: today's unit and REV's on the same recorded states, the largest difference of every derivative and
wheel force relative to its range over the rows, and of the flagship's Wz: what a change that should not change
the results is held to (forces to 1e-6 of their range, Wz to 1e-4 relative).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
WHEELSETS = ("wheelset11", "wheelset12", "wheelset21", "wheelset22")
SCENARIO = ROOT / "scenarios" / "straight-80kmh.toml"

# the states loaded once, and one pass over them per call: the work of both measures, as a program (HARNESS) and as
# a shared library loaded beside another unit's (DRIVER)
LIBRARY = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "unit.h"

#define EXPORT __attribute__((visibility("default")))
static Instance *inst;
static int n_rows, n_cols, *index_;
static double *rows;

/* path: the rows file (int n_rows, n_cols, n_const; int index[n_const + n_cols]; double constants[n_const];
 * double rows[n_rows][n_cols]); the constants (parameters) set once. 0, or 2 for a file it cannot read. */
EXPORT int bench_load(const char *path) {
    FILE *f = fopen(path, "rb");
    int n_const;
    if (!f || fread(&n_rows, sizeof n_rows, 1, f) != 1 || fread(&n_cols, sizeof n_cols, 1, f) != 1 ||
        fread(&n_const, sizeof n_const, 1, f) != 1) return 2;
    index_ = malloc(sizeof(int) * (n_const + n_cols));
    double *constants = malloc(sizeof(double) * (n_const + 1));
    rows = malloc(sizeof(double) * (size_t)n_rows * n_cols);
    if (fread(index_, sizeof(int), n_const + n_cols, f) != (size_t)(n_const + n_cols) ||
        fread(constants, sizeof(double), n_const, f) != (size_t)n_const ||
        fread(rows, sizeof(double), (size_t)n_rows * n_cols, f) != (size_t)n_rows * n_cols) return 2;
    fclose(f);
    inst = calloc(1, sizeof(Instance));
    inst->name = "benchmark";
    for (int k = 0; k < N_REAL; k++) inst->s.r[k] = REAL_START[k];
    for (int k = 0; k < N_INTEGER; k++) inst->s.i[k] = INTEGER_START[k];
    for (int k = 0; k < N_BOOLEAN; k++) inst->s.b[k] = BOOLEAN_START[k];
    for (int k = 0; k < n_const; k++) inst->s.r[index_[k]] = constants[k];
    index_ += n_const;
    return 0;
}

EXPORT int bench_rows(void) { return n_rows; }

/* one pass over the states: copied in, and with call != 0 the derivatives of each, every Real after it into out
 * (where not NULL); seconds per state */
EXPORT double bench_pass(int call, double *out) {
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int r = 0; r < n_rows; r++) {
        const double *row = rows + (size_t)r * n_cols;
        for (int c = 0; c < n_cols; c++) inst->s.r[index_[c]] = row[c];
        if (call) unit_derivatives(inst);
        if (out) memcpy(out + (size_t)r * N_REAL, inst->s.r, sizeof(double) * N_REAL);
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    return ((t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec)) / n_rows;
}
"""

# argv: rows file, passes, output file (every Real after each row's derivatives, the first pass). Prints the seconds
# per call of the fastest pass, less the fastest pass that only copies the rows in.
HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include "unit.h"

int bench_load(const char *path);
int bench_rows(void);
double bench_pass(int call, double *out);

int main(int argc, char **argv) {
    if (argc != 4 || bench_load(argv[1])) return 2;
    const int passes = atoi(argv[2]);
    double *out = malloc(sizeof(double) * (size_t)bench_rows() * N_REAL), best = 1e300, copying = 1e300;
    for (int pass = 0; pass < 2 * passes; pass++) {
        /* the even passes copy the rows in and call the derivatives, the odd ones only copy (subtracted) */
        const int call = pass % 2 == 0;
        const double took = bench_pass(call, pass == 0 ? out : NULL);
        if (call && pass > 0 && took < best) best = took;
        if (!call && took < copying) copying = took;
    }
    if (passes < 2) best = copying; /* one pass (a check of the results): no time */
    FILE *f = fopen(argv[3], "wb");
    if (!f) return 2;
    fwrite(out, sizeof(double), (size_t)bench_rows() * N_REAL, f);
    fclose(f);
    printf("%.9g\n", best - copying);
    return 0;
}
"""

# two such libraries in one process, in alternating rounds: argv today.so other.so rows.bin rounds; prints, per
# round, the two units' seconds per call (today's, the other's)
DRIVER = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

typedef int (*load_fn)(const char *);
typedef double (*pass_fn)(int, double *);

int main(int argc, char **argv) {
    if (argc != 5) return 2;
    pass_fn pass[2];
    for (int k = 0; k < 2; k++) {
        void *lib = dlopen(argv[1 + k], RTLD_NOW | RTLD_LOCAL); /* each unit's own symbols */
        if (!lib) {
            fprintf(stderr, "%s\n", dlerror());
            return 2;
        }
        load_fn load = (load_fn)dlsym(lib, "bench_load");
        pass[k] = (pass_fn)dlsym(lib, "bench_pass");
        if (!load || !pass[k] || load(argv[3])) return 2;
        pass[k](1, NULL); /* warm: the table's pages, the caches */
    }
    for (int round = 0, n = atoi(argv[4]); round < n; round++) {
        double seconds[2];
        for (int j = 0; j < 2; j++) {
            const int k = (round + j) % 2; /* today first in even rounds, the other first in odd ones */
            seconds[k] = pass[k](1, NULL) - pass[k](0, NULL);
        }
        printf("%.9g %.9g\n", seconds[0], seconds[1]);
    }
    return 0;
}
"""


def interleaved(today: Path, other: Path, rounds: int, processes: int = 15) -> dict:
    """The ratio other / today of the two units' seconds per call in one process (`DRIVER`), *rounds* rounds
    spread over *processes* processes: the median and quartiles over the rounds, each process's median and their
    median, and each unit's median and fastest ns per call."""
    from railcosim.fmi.build import _compiler, compile_flags, fmi_include_dir

    libraries = []
    for src in (today, other):
        sources = [p.name for p in sorted(src.glob("*.c")) if p.name != "harness.c"]
        subprocess.run([_compiler(), "-I.", f"-I{fmi_include_dir()}", *compile_flags(), "-shared", *sources, "-o",
                        "unit.so", "-lm"],
                       cwd=src, check=True, capture_output=True, text=True)
        libraries.append(str(src / "unit.so"))
    (today / "driver.c").write_text(DRIVER)
    subprocess.run([_compiler(), "-O2", "driver.c", "-o", "driver", "-ldl"], cwd=today, check=True,
                   capture_output=True, text=True)
    # in many processes: where the loader puts the two libraries (address randomisation) moves one against the
    # other by up to a third in some processes, the same all through a process (two copies of one unit: 0.84 to
    # 1.29 in ten processes, 1.01 to 1.12 with the randomisation off), so each process is one draw of the placement
    per_process, seconds = [], []
    for _ in range(processes):
        out = subprocess.run([str(today / "driver"), *libraries, "rows.bin", str(max(1, rounds // processes))],
                             cwd=today, check=True, capture_output=True, text=True).stdout.split()
        these = np.array(out, dtype=float).reshape(-1, 2)
        per_process.append(float(np.median(these[:, 1] / these[:, 0])))
        seconds.append(these)
    seconds = np.concatenate(seconds)
    ratios = seconds[:, 1] / seconds[:, 0]
    q1, median, q3 = np.percentile(ratios, [25, 50, 75])
    return {"rounds": len(ratios), "median": float(median), "quartiles": [float(q1), float(q3)],
            "median_per_process": per_process, "median_of_processes": float(np.median(per_process)),
            "ns_per_call": {"today": 1e9 * float(np.median(seconds[:, 0])),
                            "other": 1e9 * float(np.median(seconds[:, 1]))},
            "fastest_ns_per_call": {"today": 1e9 * float(seconds[:, 0].min()),
                                    "other": 1e9 * float(seconds[:, 1].min())}}


def unit_at(rev: str, out_dir: Path) -> Path:
    """TrackContact.fmu built from commit *rev*'s sources by that commit's build.py, into *out_dir*/*rev*."""
    tree = out_dir / f"tree-{rev}"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-f", str(tree), rev], check=True,
                   capture_output=True)
    try:
        # the build module moved into railcosim.fmi with the package's subpackages; older commits have it at the top
        code = ("import sys; sys.path.insert(0, 'src')\n"
                "try:\n    from railcosim.fmi.build import build_unit\n"
                "except ModuleNotFoundError:\n    from railcosim.build import build_unit\n"
                f"print(build_unit('TrackContact', {str(out_dir / rev)!r}))")
        built = subprocess.run([sys.executable, "-c", code], cwd=tree, capture_output=True, text=True,
                               env={**{k: v for k, v in os.environ.items()
                                       if k not in ("RAILCOSIM_ROOT", "RAILCOSIM_BUILD")},
                                    "PYTHONPATH": str(tree / "src")})
        if built.returncode != 0:
            raise SystemExit(f"building TrackContact at {rev} failed:\n{built.stderr[-3000:]}")
        return Path(built.stdout.strip().splitlines()[-1])
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], capture_output=True)


def real_names(fmu: Path) -> list[str]:
    """The unit's Real variables in the order of its R_ indices (the modelDescription's order)."""
    from fmpy import read_model_description

    return [v.name for v in read_model_description(str(fmu)).modelVariables if v.type == "Real"]


def flagship_states(duration: float) -> dict[str, np.ndarray]:
    """Every Real of the four wheelsets at every macro step of the flagship (today's units): name -> (rows,)."""
    from railcosim.fmi.build import ensure_unit
    from railcosim.cosim.master import Master
    from railcosim.scenario.files import load_scenario
    from railcosim.vehicle.simulate import track_of
    from railcosim.vehicle.settings import settings_of
    from railcosim.vehicle.car import vehicle_system

    scenario = load_scenario(SCENARIO, [f"simulation.duration_s={duration}"])
    s = settings_of(scenario)
    vehicle = vehicle_system(scenario, duration, track_of(scenario, s.speed_kmh / 3.6 * duration + 40.0))
    names = real_names(ensure_unit("TrackContact"))
    record = [f"{w}.{n}" for w in WHEELSETS for n in names]
    result = Master(vehicle.system, s.macro_step_s, order=s.order, extrapolation=s.extrapolation, record=record,
                    output_interval=s.macro_step_s).run(duration)
    return {n: np.concatenate([result[f"{w}.{n}"][1:] for w in WHEELSETS]) for n in names}


def harness(fmu: Path, states: dict[str, np.ndarray], work: Path) -> Path:
    """The C program of *fmu*'s own sources that calls its unit_derivatives on *states* (its folder)."""
    from railcosim.fmi.build import _compiler, compile_flags, fmi_include_dir

    src = Path(tempfile.mkdtemp(prefix="harness-", dir=work))
    with zipfile.ZipFile(fmu) as z:
        for name in z.namelist():
            if name.startswith("sources/") and not name.endswith("/"):
                (src / Path(name).name).write_bytes(z.read(name))
    (src / "harness.c").write_text(HARNESS)
    (src / "library.c").write_text(LIBRARY)
    names = real_names(fmu)
    given = [n for n in names if n in states and not n.startswith("der(")]
    constant = [n for n in given if np.all(states[n] == states[n][0])]  # parameters: set once, in the first row
    given = [n for n in given if n not in constant]
    index = np.array([names.index(n) for n in constant + given], dtype=np.int32)
    rows = np.column_stack([states[n] for n in given]).astype(float)
    with open(src / "rows.bin", "wb") as f:
        np.array([rows.shape[0], rows.shape[1], len(constant)], dtype=np.int32).tofile(f)
        index.tofile(f)
        np.array([states[n][0] for n in constant], dtype=float).tofile(f)
        rows.tofile(f)
    (src / "names.json").write_text(json.dumps(names))
    flags = [f for f in compile_flags() if f not in ("-fPIC", "-fvisibility=hidden")]
    sources = [str(p.name) for p in sorted(src.glob("*.c"))]
    subprocess.run([_compiler(), "-I.", f"-I{fmi_include_dir()}", *flags, *sources, "-o", "harness", "-lm"],
                   cwd=src, check=True, capture_output=True, text=True)
    return src


def derivative_cost(src: Path, passes: int) -> tuple[float, dict]:
    """(seconds per unit_derivatives call, every Real after each call by name) from the program in *src*."""
    out = subprocess.run([str(src / "harness"), "rows.bin", str(passes), "out.bin"], cwd=src, check=True,
                         capture_output=True, text=True).stdout.split()
    names = json.loads((src / "names.json").read_text())
    values = np.fromfile(src / "out.bin").reshape(-1, len(names))
    return float(out[0]), {n: values[:, k] for k, n in enumerate(names)}


def side_by_side(today: Path, other: Path, times: int) -> dict:
    """The ratio other / today of the two programs' ns per call, run at once on cores 0 and 1, *times* pairs of
    runs with the cores swapped between the two runs of a pair. A pair's figure is the geometric mean of its two
    ratios, in which a difference between the two cores' speeds cancels (a virtual machine's cores need not run
    alike); the median and quartiles over the pairs."""
    def start(src: Path, core: int) -> subprocess.Popen:
        return subprocess.Popen([str(src / "harness"), "rows.bin", "5", os.devnull], cwd=src, text=True,
                                stdout=subprocess.PIPE, preexec_fn=lambda: os.sched_setaffinity(0, {core}))

    def ratio(cores: tuple[int, int]) -> float:
        running = [start(today, cores[0]), start(other, cores[1])]
        a, b = (float(p.communicate()[0].split()[0]) for p in running)
        return b / a

    pairs = [math.sqrt(ratio((0, 1)) * ratio((1, 0))) for _ in range(times)]
    q1, median, q3 = statistics.quantiles(pairs, n=4)
    return {"pairs": times, "median": median, "quartiles": [q1, q3]}


def in_car(fmu: Path | None, duration: float) -> dict:
    """The flagship's summary with *fmu* as its TrackContact (today's when None)."""
    from railcosim.scenario.files import load_scenario
    from railcosim.vehicle.simulate import run_scenario

    scenario = load_scenario(SCENARIO, [f"simulation.duration_s={duration}", "simulation.settle_s=5.0"])
    with tempfile.TemporaryDirectory() as out:
        return run_scenario(scenario, out, show_progress=False, fmus={"TrackContact": fmu} if fmu else None,
                            artifacts=False)


def compared(today: dict, before: dict) -> dict:
    """The largest difference of each derivative and wheel force, relative to its range over the rows."""
    worst = {}
    for n in today:
        if n in before and (n.startswith("der(") or n.startswith("wheel[")):
            span = float(np.ptp(before[n]))
            worst[n] = float(np.max(np.abs(today[n] - before[n]))) / span if span > 0 else float(
                np.max(np.abs(today[n] - before[n])))
    name = max(worst, key=worst.get)
    return {"largest": name, "difference_of_range": worst[name]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", default="484ac52", help="the earlier commit (default 484ac52), or a built "
                                                               "TrackContact.fmu")
    parser.add_argument("--check", metavar="REV", help="compare today's results with the unit at REV")
    parser.add_argument("--repeat", type=int, default=5, help="passes over the states, and runs in the car")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds of the flagship runs")
    parser.add_argument("--no-car", action="store_true", help="leave out the runs in the car")
    parser.add_argument("--side-by-side", type=int, metavar="N", default=0,
                        help="also run the two programs at once on two cores, N pairs of runs (needs cores 0 and 1)")
    parser.add_argument("--interleaved", type=int, metavar="N", default=0,
                        help="also run the two units in one process in N alternating rounds (robust to the "
                             "machine's drift)")
    parser.add_argument("--processes", type=int, metavar="P", default=15,
                        help="the interleaved rounds spread over P processes, each a draw of where the loader "
                             "places the two units (default 15)")
    parser.add_argument("--states", type=Path, help="keep the recorded states in this .npz, and read them from it "
                                                    "when it exists (for repeated runs while changing the unit)")
    args = parser.parse_args(argv)
    from railcosim.fmi.build import ensure_unit

    today_fmu = ensure_unit("TrackContact")
    if args.states and args.states.is_file():
        states = dict(np.load(args.states))
    else:
        states = flagship_states(args.duration)
        if args.states:
            np.savez(args.states, **states)
    out: dict = {"rows": int(next(iter(states.values())).size)}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        old_fmu = Path(args.against) if args.against.endswith(".fmu") else unit_at(args.against, work)
        programs = {"today": harness(today_fmu, states, work), args.against: harness(old_fmu, states, work)}
        best = {k: float("inf") for k in programs}
        for _ in range(args.repeat):  # interleaved: the fastest of each, the least disturbed by other load
            for key, src in programs.items():
                seconds, values = derivative_cost(src, 10)
                best[key] = min(best[key], seconds)
                if key == "today":
                    values_today = values
        out["derivatives_ns_per_call"] = {k: 1e9 * v for k, v in best.items()}
        out["derivatives_speedup"] = best[args.against] / best["today"]
        if args.side_by_side:
            if len(os.sched_getaffinity(0)) < 2 or not {0, 1} <= os.sched_getaffinity(0):
                raise SystemExit("--side-by-side needs cores 0 and 1 for this process")
            out["side_by_side_speedup"] = side_by_side(programs["today"], programs[args.against], args.side_by_side)
        if args.interleaved:
            out["interleaved_speedup"] = interleaved(programs["today"], programs[args.against], args.interleaved,
                                                     args.processes)
        if not args.no_car:
            car = {"today": [], args.against: []}
            for _ in range(args.repeat):  # interleaved, so that a load on the machine weighs on both alike
                for key, fmu in (("today", None), (args.against, old_fmu)):
                    s = in_car(fmu, args.duration)
                    car[key].append(s["units_s_by_unit"]["TrackContact"] / s["simulated_s"])  # the model's name
            car = {k: 1e3 * statistics.median(v) for k, v in car.items()}
            out["in_car_ms_per_simulated_s"] = car
            out["in_car_speedup"] = car[args.against] / car["today"]
        if args.check:
            check_fmu = old_fmu if args.check == args.against else unit_at(args.check, work)
            _, values_check = derivative_cost(harness(check_fmu, states, work), 1)
            wz_now, wz_ref = in_car(None, args.duration), in_car(check_fmu, args.duration)
            out["check"] = {"against": args.check, **compared(values_today, values_check),
                            "wz_vertical_relative": abs(wz_now["wz_vertical_mean"] / wz_ref["wz_vertical_mean"] - 1),
                            "wz_lateral_relative": abs(wz_now["wz_lateral_mean"] / wz_ref["wz_lateral_mean"] - 1)}
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
