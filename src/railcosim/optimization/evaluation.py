"""One GA individual's fitness: its air suspension set given to the AirSpring unit, the scenario run, Wz.

``evaluate(genome, scenario_path, overrides)`` runs in a worker process (or a Dask worker): it runs the scenario
with the genome's set as the air springs' parameters (set on each instance before its initialisation, as every
scenario value is) and returns plain data. The unit is the same in every evaluation: rebuilt with the set as its
defaults, it gives the same Wz to the bit (tests/test_optimize.py), and that rebuild, a compile and fmpy's
validation, is done once, for the best set (`GARun.export`, ``railcosim optimize --export``). ``FitnessCache``
keeps every result under a key of the genome and of everything else the result depends on (the scenario as
loaded, the units' sources, a swapped unit's file, this package's code), so that a repeated individual is never
simulated twice, in one run or across runs.

The units reach the workers as the bytes of their FMU files, sent once per worker (a local worker's initializer,
or Dask's scatter to every worker) and written and unpacked once per worker process; nothing live is pickled.
Evaluations run in worker processes only, so that a unit that crashes ends its worker, which is replaced, and the
evaluation is recorded as failed; the run goes on.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import logging
import os
import shutil
import sqlite3
import tempfile
import time
import weakref
from pathlib import Path

from railcosim.optimization.genome import decode

log = logging.getLogger(__name__)

__all__ = ["evaluate", "FitnessCache", "context_key", "Evaluator", "unit_files"]

GA_KEYS = ("pipeDiameter", "pipeLength", "reservoirVolume")
FIXED_UNITS = ("Bogie", "Carbody", "TrackContact")  # those the genome does not touch: a scenario may swap them
GA_UNIT = "AirSpring"  # the unit whose parameters the genome sets: this repository's, even where a scenario swaps it


def unit_files(names=FIXED_UNITS, scenario=None) -> dict[str, bytes]:
    """The units' FMU files as bytes to ship to workers: the scenario's swapped units (``[units.<Name>]``) where it
    swaps one, else this repository's build."""
    from railcosim.fmi.build import ensure_unit
    from railcosim.vehicle.car import swaps_of

    swaps = swaps_of(scenario) if scenario is not None else {}
    return {name: (swaps[name].fmu if name in swaps else ensure_unit(name)).read_bytes() for name in names}


_SHIPPED: dict[str, bytes] = {}          # what this worker process was given at its start
_WRITTEN: dict[str, dict[str, Path]] = {}  # digest of shipped units -> where this process wrote them


def _receive(files: dict[str, bytes], tmp_root: str | None = None) -> None:
    """A local worker's initializer: keep the shipped units for all evaluations of this process, and put its
    temporary files into a folder of *tmp_root*, which the pool's owner removes (a worker that a unit crashes runs
    no exit handler of its own)."""
    _SHIPPED.update(files)
    if tmp_root is not None:
        os.environ["TMPDIR"] = tempfile.tempdir = tempfile.mkdtemp(prefix="worker-", dir=tmp_root)


def _written(files: dict[str, bytes]) -> dict[str, Path]:
    """The shipped units as FMU files of this process, written once (and so unpacked once: units.Unit)."""
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    key = digest.hexdigest()
    if key not in _WRITTEN:
        folder = Path(tempfile.mkdtemp(prefix="railcosim-worker-"))
        atexit.register(shutil.rmtree, folder, True)
        for name, data in files.items():
            (folder / f"{name}.fmu").write_bytes(data)
        _WRITTEN[key] = {name: folder / f"{name}.fmu" for name in files}
    return _WRITTEN[key]


def context_key(scenario_path: str | Path, overrides: list[str]) -> str:
    """A digest of everything a fitness depends on besides the genome."""
    from railcosim.fmi.build import _inputs_digest, default_start_values
    from railcosim.scenario.files import load_scenario

    scenario = load_scenario(scenario_path, overrides)
    data = json.loads(json.dumps(scenario.data, default=str))
    for k in GA_KEYS:
        data.get("air_spring", {}).pop(k, None)
    h = hashlib.sha256(json.dumps(data, sort_keys=True).encode())
    for unit in ("AirSpring", "Bogie", "Carbody", "TrackContact", "Track"):
        h.update(_inputs_digest(unit, default_start_values(unit)).encode())
    from railcosim.vehicle.car import swaps_of

    for name, swap in sorted(swaps_of(scenario).items()):  # a swapped unit by its content, not only its path
        h.update(name.encode() + b"\0" + hashlib.sha256(swap.fmu.read_bytes()).digest())
    package = Path(__file__).parents[1]
    for module in ("vehicle/car.py", "vehicle/settings.py", "vehicle/simulate.py", "vehicle/track_unit.py",
                   "comfort/sperling.py", "vehicle/track.py", "cosim/master.py", "cosim/kernel.c"):
        h.update((package / module).read_bytes())
    return h.hexdigest()


def evaluate(genome: str, scenario_path: str, overrides: list[str], units: dict[str, Path] | None = None) -> dict:
    """Wz of the scenario with the genome's air suspension set (plain data; errors are raised). *units*: FMU files
    to use instead of this repository's build, by unit name (an ``AirSpring`` among them is given the set)."""
    from railcosim.fmi.build import ensure_unit
    from railcosim.scenario.files import load_scenario
    from railcosim.vehicle.simulate import run_scenario

    started = time.perf_counter()
    units = dict(units or {})
    if GA_UNIT not in units:
        units[GA_UNIT] = ensure_unit(GA_UNIT)
    sets = [f"air_spring.{k}={v!r}" for k, v in decode(genome).start_values().items()]
    with tempfile.TemporaryDirectory(prefix="railcosim-ga-") as tmp:
        summary = run_scenario(load_scenario(scenario_path, list(overrides) + sets), Path(tmp) / "run",
                               show_progress=False, fmus=units, artifacts=False,
                               time_units=False)  # the units' own seconds are not wanted here: 5 % of the loop
    # seconds: the evaluation whole, in its process; stepping_s: of that, the C kernel's stepping loop alone (what
    # no change outside the units can shorten: benchmarks/ga.py's floor)
    return {"genome": genome, "wz": summary["wz_vertical_mean"], "wz_lateral": summary["wz_lateral_mean"],
            "seconds": time.perf_counter() - started, "stepping_s": summary["stepping_s"]}


class FitnessCache:
    """Results by (context, genome), in SQLite (safe for several processes, kept between runs)."""

    def __init__(self, path: str | Path, context: str):
        self.path, self.context = Path(path), context
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self._db() as db:
            db.execute("CREATE TABLE IF NOT EXISTS fitness (context TEXT, genome TEXT, result TEXT, "
                       "PRIMARY KEY (context, genome))")

    def _db(self) -> sqlite3.Connection:
        return sqlite3.connect(self.path, timeout=60)

    def get(self, genome: str) -> dict | None:
        with self._db() as db:
            row = db.execute("SELECT result FROM fitness WHERE context = ? AND genome = ?",
                             (self.context, genome)).fetchone()
        return json.loads(row[0]) if row else None

    def put(self, genome: str, result: dict) -> None:
        with self._db() as db:
            db.execute("INSERT OR REPLACE INTO fitness VALUES (?, ?, ?)", (self.context, genome, json.dumps(result)))


def _attempt(genome: str, scenario_path: str, overrides: list[str], files: dict[str, bytes] | None = None) -> dict:
    """One evaluation, retried once; a second failure comes back as {"error": ...} instead of ending the run.
    *files*: shipped units (else those this process received at its start, else this repository's build)."""
    import traceback

    last = ""
    for _ in range(2):
        try:
            shipped = files or _SHIPPED
            return evaluate(genome, scenario_path, overrides, _written(shipped) if shipped else None)
        except Exception as e:  # a unit's error, a crash of the build: recorded, not fatal
            last = f"{type(e).__name__}: {e}\n{traceback.format_exc(limit=3)}"
    return {"genome": genome, "error": last}


def _checked(scenario_path: str, overrides: list[str]):
    """The scenario, its car assembled once here: a swapped unit that does not fit fails now, not in every worker."""
    from railcosim.scenario.files import load_scenario
    from railcosim.vehicle.simulate import track_of
    from railcosim.vehicle.settings import settings_of
    from railcosim.vehicle.car import swaps_of, vehicle_system

    scenario = load_scenario(scenario_path, overrides)
    s = settings_of(scenario)
    vehicle_system(scenario, s.duration_s, track_of(scenario, s.speed_kmh / 3.6 * s.duration_s + 40.0))
    if GA_UNIT in swaps_of(scenario):
        log.warning(f"{scenario.path}: the GA tunes the parameters of this package's {GA_UNIT} unit; the scenario's "
                    f"[units.{GA_UNIT}] is not used in its evaluations")
    return scenario


class Evaluator:
    """The GA's ``evaluate_all``: cached results first, the rest in parallel on *workers* local processes (kept for
    the whole run), or on a Dask cluster (*scheduler*: an address such as tcp://host:8786, or a distributed.Client).
    The units are built here, once, and reach the workers as bytes (see the module's text)."""

    def __init__(self, scenario_path: str | Path, overrides: list[str], cache: FitnessCache | None = None,
                 workers: int = 1, scheduler=None):
        """Evaluations always run in worker processes (one at least), so that a unit that crashes takes down a
        worker, not the run."""
        from railcosim.fmi.build import ensure_unit

        for unit in ("AirSpring", "Bogie", "Carbody", "TrackContact"):
            ensure_unit(unit)  # before any worker starts: they then find them built
        self.scenario_path, self.overrides = str(scenario_path), list(overrides)
        self.cache, self.workers, self.scheduler = cache, workers, scheduler
        self._pool = None
        self._tmp = None  # the workers' temporary files, removed with the pool
        self._files = {**unit_files(scenario=_checked(self.scenario_path, self.overrides)),
                       GA_UNIT: ensure_unit(GA_UNIT).read_bytes()}
        self._scattered = None  # the files on every Dask worker

    def __call__(self, genomes: list[str]) -> dict[str, dict]:
        out, todo = {}, []
        for g in genomes:
            hit = self.cache.get(g) if self.cache else None
            if hit is not None:
                out[g] = {**hit, "simulated": False}
            else:
                todo.append(g)
        for result in self._map(todo):
            g = result["genome"]
            if "error" not in result and self.cache:
                self.cache.put(g, result)
            out[g] = {**result, "simulated": True}
        return out

    def _map(self, genomes: list[str]) -> list[dict]:
        if not genomes:
            return []
        args = (self.scenario_path, self.overrides)
        if self.scheduler is not None:
            try:
                from distributed import Client
            except ImportError:
                raise RuntimeError("a Dask scheduler needs Dask's distributed package: "
                                   "pip install 'railcosim[dask]'") from None

            if not isinstance(self.scheduler, Client):
                self.scheduler = Client(self.scheduler)
            if self._scattered is None:
                self._scattered = self.scheduler.scatter([self._files], broadcast=True)[0]
            futures = self.scheduler.map(_attempt, genomes, *([a] * len(genomes) for a in args),
                                         files=self._scattered, pure=False)
            out = []
            for g, future in zip(genomes, futures):
                try:
                    out.append(future.result())
                except Exception as e:  # the evaluation took its worker down with it (KilledWorker), or Dask failed
                    out.append({"genome": g, "error": f"the evaluation ended its Dask worker: {type(e).__name__}: {e}"})
            return out
        from concurrent.futures.process import BrokenProcessPool

        futures = [self._worker_pool().submit(_attempt, g, *args) for g in genomes]
        out, crashed = {}, []
        for g, future in zip(genomes, futures):
            try:
                out[g] = future.result()
            except BrokenProcessPool:  # a worker died (a unit crashed): which evaluation did it is found below
                crashed.append(g)
        if crashed:
            self.close()
            for g in crashed:
                out[g] = self._alone(g)
        return [out[g] for g in genomes]

    def _worker_pool(self, workers: int | None = None):
        """The run's pool of worker processes (or, with *workers*, a new one)."""
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        if self._pool is not None and workers is None:
            return self._pool
        # one thread of numerical libraries per worker: an evaluation is a single-threaded C loop, and idle
        # BLAS threads spinning beside it take the other worker's core (set before the workers start)
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")
        if self._tmp is None:
            self._tmp = tempfile.mkdtemp(prefix="railcosim-workers-")
            # removed by close(), or, where a script drops its Evaluator without it, with the Evaluator or at the exit
            self._remove_tmp = weakref.finalize(self, shutil.rmtree, self._tmp, True)
        pool = ProcessPoolExecutor(max_workers=max(1, workers or self.workers),
                                   mp_context=multiprocessing.get_context("spawn"), initializer=_receive,
                                   initargs=(self._files, self._tmp))
        if workers is None:
            self._pool = pool
        return pool

    def _alone(self, genome: str) -> dict:
        """One evaluation in a process of its own, twice at most: a crash is then recorded as its failure."""
        from concurrent.futures.process import BrokenProcessPool

        for _ in range(2):
            pool = self._worker_pool(workers=1)
            try:
                return pool.submit(_attempt, genome, self.scenario_path, self.overrides).result()
            except BrokenProcessPool:
                pass
            finally:
                pool.shutdown()
        return {"genome": genome, "error": "the evaluation crashed its worker process, twice (a unit died: a signal "
                                           "such as SIGSEGV, or the process ran out of memory)"}

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        if self._tmp is not None:
            self._remove_tmp()
            self._tmp = None

    def __enter__(self) -> "Evaluator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
