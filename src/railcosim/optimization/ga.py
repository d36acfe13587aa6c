"""The paper's genetic algorithm over the air suspension set, resumable, on local workers or a Dask cluster.

The algorithm (paper, section "GA"): a population of 20-bit genomes (``genome.py``), seeded with Table 10; fitness
1/(Wz - 1.5); elitism (the best individual passes unchanged); parents chosen in proportion to their fitness
(roulette); two-point crossover; bitwise inversion mutation. Written here with numpy's Generator, so that one seed
gives one run, and a run checkpointed after every generation resumes to the same result.

Limits (``max_volume_l``, ``max_length_cm``) make a set that needs more room than there is infeasible: its fitness
is 0, so selection passes it by.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from railcosim.optimization.genome import BITS, TABLE_10, decode, encode
from railcosim.common.results import write_json

__all__ = ["GAConfig", "run_ga", "run_pareto", "pareto_front", "fitness_of", "CheckpointError", "check_resume"]

log = logging.getLogger(__name__)


class CheckpointError(RuntimeError):
    """A checkpoint does not belong to this run (another configuration) or cannot be read."""


@dataclass
class GAConfig:
    population: int = 6
    generations: int = 400
    seed: int = 1
    crossover_rate: float = 0.8
    mutation_rate: float = 0.05      # per bit
    max_volume_l: float | None = None
    max_length_cm: float | None = None
    context: str = ""                # what the fitness depends on besides the genome (scenario, units, code)

    def check(self) -> None:
        if self.population < 2:
            raise ValueError(f"population {self.population}: at least 2 (one elite and one offspring)")
        if self.generations < 1:
            raise ValueError(f"generations {self.generations}: at least 1")
        for name in ("crossover_rate", "mutation_rate"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} {getattr(self, name)} must lie in [0, 1]")


def fitness_of(wz: float | None) -> float:
    """The paper's fitness 1/(Wz - 1.5); 0 for a failed or infeasible individual."""
    if wz is None or not math.isfinite(wz) or wz <= 1.5:
        return 0.0
    return 1.0 / (wz - 1.5)


def _feasible(genome: str, config: GAConfig) -> bool:
    s = decode(genome)
    return (config.max_volume_l is None or s.volume_l <= config.max_volume_l) and (
        config.max_length_cm is None or s.length_cm <= config.max_length_cm)


def initial_population(config: GAConfig, rng: np.random.Generator) -> list[str]:
    """Table 10 first (the paper's six), then random genomes if the population is larger."""
    seeds = [encode(*t) for t in TABLE_10][:config.population]
    while len(seeds) < config.population:
        seeds.append("".join(map(str, rng.integers(0, 2, BITS))))
    return seeds


def _roulette(fitness: np.ndarray, rng: np.random.Generator) -> int:
    total = fitness.sum()
    if total <= 0:
        return int(rng.integers(len(fitness)))
    return int(rng.choice(len(fitness), p=fitness / total))


def _two_point(a: str, b: str, rng: np.random.Generator) -> tuple[str, str]:
    i, j = sorted(rng.choice(np.arange(1, BITS), size=2, replace=False))
    return a[:i] + b[i:j] + a[j:], b[:i] + a[i:j] + b[j:]


def _mutate(g: str, rate: float, rng: np.random.Generator) -> str:
    flips = rng.random(BITS) < rate
    return "".join(("1" if c == "0" else "0") if f else c for c, f in zip(g, flips))


def next_generation(population: list[str], fitness: np.ndarray, config: GAConfig,
                    rng: np.random.Generator) -> list[str]:
    """Elitism, roulette selection, two-point crossover, bitwise inversion mutation."""
    elite = population[int(np.argmax(fitness))]
    children = [elite]
    while len(children) < config.population:
        a, b = population[_roulette(fitness, rng)], population[_roulette(fitness, rng)]
        if rng.random() < config.crossover_rate:
            a, b = _two_point(a, b, rng)
        for child in (a, b):
            if len(children) < config.population:
                children.append(_mutate(child, config.mutation_rate, rng))
    return children


@dataclass
class _State:
    generation: int
    population: list[str]
    rng: dict
    history: list[dict] = field(default_factory=list)
    requests: int = 0
    runs: int = 0
    failures: list[dict] = field(default_factory=list)


def _save(out: Path, config: GAConfig, state: _State) -> None:
    write_json(out / "checkpoint.json", {"config": asdict(config), "state": asdict(state)})


def _load(out: Path, config: GAConfig) -> _State:
    path = out / "checkpoint.json"
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise CheckpointError(f"{path}: cannot be read to resume: {e}") from None
    if not isinstance(data, dict) or not isinstance(data.get("config"), dict) or not isinstance(data.get("state"),
                                                                                                   dict):
        raise CheckpointError(f"{path}: cannot be read to resume: not a checkpoint of railcosim optimize (expected "
                              "an object with 'config' and 'state')")
    if data["config"] != asdict(config):
        diff = {k: (data["config"].get(k), v) for k, v in asdict(config).items() if data["config"].get(k) != v}
        raise CheckpointError(f"{path}: the checkpoint is of another run; differences (checkpoint, now): {diff}")
    try:
        state = _State(**data["state"])
        np.random.default_rng().bit_generator.state = state.rng  # what the resumed run will do with it
        if not (isinstance(state.generation, int) and isinstance(state.population, list)
                and isinstance(state.history, list)):
            raise TypeError("generation, population or history of the wrong type")
    except (TypeError, ValueError, KeyError) as e:
        raise CheckpointError(f"{path}: cannot be read to resume: its state is damaged ({e})") from None
    return state


def _say_what_is_replaced(out: Path) -> None:
    """A fresh run over the checkpoint of an interrupted one: say so (it is replaced; --resume would continue)."""
    try:
        done = json.loads((out / "checkpoint.json").read_text())["state"]["generation"]
        planned = json.loads((out / "checkpoint.json").read_text())["config"]["generations"]
    except (OSError, ValueError, KeyError, TypeError):
        return
    if done < planned:
        log.info(f"{out} holds the checkpoint of an interrupted run ({done} of {planned} generations); "
                 "this run starts anew and replaces it (--resume would have continued it)")


def check_resume(config: GAConfig, out_dir: str | Path) -> None:
    """What ``--resume`` will read, read now: a checkpoint that cannot be resumed fails before any worker starts
    (CheckpointError), not after the car is built and the workers are up."""
    if (Path(out_dir) / "checkpoint.json").exists():
        _load(Path(out_dir), config)


def run_ga(config: GAConfig, out_dir: str | Path, evaluate_all: Callable[[list[str]], dict[str, dict]],
           resume: bool = False, progress: Callable[[int, dict], None] | None = None) -> dict:
    """Run the GA; *evaluate_all* maps the genomes that need a simulation to results ({"wz": ...} or
    {"error": ...}). Checkpoints after every generation into *out_dir*; returns the summary (also written)."""
    from railcosim.common.results import claim, release

    config.check()
    out = Path(out_dir)
    theirs = claim(out)  # a folder of the user's is refused; a second run into it too
    try:
        return _run_ga(config, out, evaluate_all, resume, progress)
    finally:
        release(out, theirs)


def _run_ga(config: GAConfig, out: Path, evaluate_all: Callable[[list[str]], dict[str, dict]], resume: bool,
            progress: Callable[[int, dict], None] | None) -> dict:
    (out / "summary.json").unlink(missing_ok=True)  # ours (claimed): a summary of a finished run, replaced at the end
    if resume and (out / "checkpoint.json").exists():
        state = _load(out, config)
    else:
        _say_what_is_replaced(out)
        rng = np.random.default_rng(config.seed)
        state = _State(generation=0, population=initial_population(config, rng), rng=rng.bit_generator.state)
    rng = np.random.default_rng()
    rng.bit_generator.state = state.rng
    known: dict[str, dict] = {}
    for h in state.history:
        known.update(h["results"])
    started = time.perf_counter()
    while state.generation < config.generations:
        state.requests += len(state.population)
        needed = sorted({g for g in state.population if g not in known and _feasible(g, config)})
        simulated = 0
        if needed:
            results = evaluate_all(needed)
            simulated = sum(1 for g in needed if results[g].get("simulated"))
            state.runs += simulated
            known.update(results)
            state.failures += [{"genome": g, "error": r["error"], "generation": state.generation}
                               for g, r in results.items() if "error" in r]
        fitness = np.array([fitness_of(known.get(g, {}).get("wz")) if _feasible(g, config) else 0.0
                            for g in state.population])
        best = int(np.argmax(fitness))
        record = {"generation": state.generation, "simulated": simulated, "mean_fitness": float(fitness.mean()),
                  "best_fitness": float(fitness[best]), "best_genome": state.population[best],
                  "best_wz": known.get(state.population[best], {}).get("wz"), "population": list(state.population),
                  "results": {g: known[g] for g in state.population if g in known}}
        state.history.append(record)
        state.population = next_generation(state.population, fitness, config, rng)
        state.generation += 1
        state.rng = rng.bit_generator.state
        _save(out, config, state)
        if progress:
            progress(state.generation, record)
    return _summary(out, config, state, time.perf_counter() - started)


def _summary(out: Path, config: GAConfig, state: _State, seconds: float) -> dict:
    last = state.history[-1]
    best = min((h for h in state.history if h["best_wz"] is not None), key=lambda h: h["best_wz"], default=last)
    s = decode(best["best_genome"])
    table = []
    for g in last["population"]:
        d = decode(g)
        wz = last["results"].get(g, {}).get("wz")
        table.append({"genome": g, "diameter_mm": d.diameter_mm, "length_cm": d.length_cm, "volume_l": d.volume_l,
                      "wz": wz, "fitness": fitness_of(wz) if _feasible(g, config) else 0.0})
    summary = {
        "best_genome": best["best_genome"], "best_set": {"diameter_mm": s.diameter_mm, "length_cm": s.length_cm,
                                                         "volume_l": s.volume_l},
        "best_wz": best["best_wz"], "simulations_run": state.runs, "fitness_requests": state.requests,
        "cache_hit_rate": 1.0 - state.runs / max(1, state.requests),
        "generations": [{k: h.get(k) for k in ("generation", "simulated", "mean_fitness", "best_fitness", "best_wz",
                                               "best_genome")} for h in state.history],
        "final_population": table, "failures": state.failures, "config": asdict(config), "wall_s": seconds,
    }
    write_json(out / "summary.json", summary)
    return summary


def pareto_front(results: dict[str, dict]) -> list[dict]:
    """The sets no other set beats in both Wz and reservoir volume, from evaluated results {genome: {"wz": ...}},
    by increasing volume."""
    points = sorted(((decode(g).volume_l, r["wz"], g) for g, r in results.items()
                     if r.get("wz") is not None and math.isfinite(r["wz"])))
    front, best = [], math.inf
    for volume, wz, g in points:
        if wz < best:
            s = decode(g)
            front.append({"genome": g, "volume_l": volume, "wz": wz, "diameter_mm": s.diameter_mm,
                          "length_cm": s.length_cm})
            best = wz
    return front


def run_pareto(config: GAConfig, volumes_l: list[float], out_dir: str | Path, evaluate_all, resume: bool = False,
               progress=None) -> dict:
    """Wz against reservoir volume by the epsilon-constraint method: one GA per volume limit (sharing the fitness
    cache), then the non-dominated sets among everything evaluated. Writes pareto.json; returns it."""
    from railcosim.common.results import claim, release

    out = Path(out_dir)
    theirs = claim(out)
    try:
        return _run_pareto(config, volumes_l, out, evaluate_all, resume, progress)
    finally:
        release(out, theirs)


def _run_pareto(config: GAConfig, volumes_l: list[float], out: Path, evaluate_all, resume: bool, progress) -> dict:
    seen: dict[str, dict] = {}

    def remember(genomes):
        results = evaluate_all(genomes)
        seen.update({g: r for g, r in results.items() if "wz" in r})
        return results

    runs = []
    for volume in sorted(volumes_l):
        c = GAConfig(**{**asdict(config), "max_volume_l": float(volume)})
        s = run_ga(c, out / f"max_{volume:g}L", remember, resume=resume, progress=progress)
        runs.append({"max_volume_l": volume, "best_wz": s["best_wz"], "best_set": s["best_set"],
                     "simulations_run": s["simulations_run"]})
        for h in json.loads((out / f"max_{volume:g}L" / "checkpoint.json").read_text())["state"]["history"]:
            seen.update({g: r for g, r in h["results"].items() if "wz" in r})
    result = {"method": "epsilon-constraint: the GA's best Wz for each reservoir volume limit",
              "limits": runs, "front": pareto_front(seen)}
    write_json(out / "pareto.json", result)
    return result
