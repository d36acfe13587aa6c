"""The GA: the genome of eqs. (15)-(17), its operators, determinism, resuming after a kill, the fitness cache."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

from railcosim.optimization.genome import decode, encode
from railcosim.optimization.ga import GAConfig, fitness_of, next_generation, run_ga


def test_decoding_matches_the_paper_table_11():
    s = decode("011010" + "1100110" + "1101111")
    assert (round(s.diameter_mm, 1), round(s.length_cm, 1), round(s.volume_l, 1)) == (44.8, 650.4, 176.1)
    assert decode("0" * 20).label() == "20.0 mm, 0.400 m, 10.0 L"
    assert encode(40, 220, 40) == "010101" + "0011110" + "0010100"
    with pytest.raises(ValueError, match="expected 20 bits"):
        decode("0101")


def surrogate(genomes):
    """A smooth Wz over the set (a bowl with its minimum at 45 mm, 6.5 m, 176 L): cheap, for the GA's mechanics."""
    out = {}
    for g in genomes:
        s = decode(g)
        wz = 2.5 + ((s.diameter_mm - 45) / 60) ** 2 + ((s.length_cm - 650) / 760) ** 2 + ((s.volume_l - 176) / 190) ** 2
        out[g] = {"wz": wz, "simulated": True}
    return out


def test_fitness_is_the_papers():
    assert fitness_of(3.131) == pytest.approx(1 / 1.631)
    assert fitness_of(None) == 0.0 and fitness_of(1.4) == 0.0


def test_elitism_keeps_the_best_and_the_population_size():
    rng = np.random.default_rng(3)
    pop = [encode(40, 220, 40), encode(68, 648, 55), encode(20, 200, 80), encode(80, 40, 10)]
    fit = np.array([0.5, 0.9, 0.2, 0.1])
    nxt = next_generation(pop, fit, GAConfig(population=4), rng)
    assert len(nxt) == 4 and nxt[0] == pop[1]


def test_same_seed_same_run_and_the_search_improves(tmp_path):
    config = GAConfig(generations=15, seed=7)
    a = run_ga(config, tmp_path / "a", surrogate)
    b = run_ga(GAConfig(generations=15, seed=7), tmp_path / "b", surrogate)
    assert a["generations"] == b["generations"] and a["final_population"] == b["final_population"]
    assert a["best_wz"] <= a["generations"][0]["best_wz"]
    assert a["fitness_requests"] == 15 * 6 and a["simulations_run"] < a["fitness_requests"]  # repeats are not rerun
    c = run_ga(GAConfig(generations=15, seed=8), tmp_path / "c", surrogate)
    assert c["generations"] != a["generations"]


def test_limits_make_big_sets_infeasible(tmp_path):
    s = run_ga(GAConfig(generations=10, seed=2, max_volume_l=60.0), tmp_path, surrogate)
    assert s["best_set"]["volume_l"] <= 60.0
    for row in s["final_population"]:
        if row["volume_l"] > 60.0:
            assert row["fitness"] == 0.0


def test_a_killed_run_resumes_to_the_same_result(tmp_path):
    # the run is killed (os._exit, as kill -9 would) after its third generation's checkpoint, then resumed
    script = textwrap.dedent(f"""
        import os, sys
        sys.path.insert(0, {str(os.path.dirname(__file__))!r})
        from test_optimize import surrogate
        from railcosim.optimization.ga import GAConfig, run_ga
        kill_after = int(sys.argv[2])
        def progress(generation, record):
            if generation == kill_after:
                os._exit(9)
        run_ga(GAConfig(generations=12, seed=5), sys.argv[1], surrogate, resume=True, progress=progress)
    """)
    out = tmp_path / "run"
    first = subprocess.run([sys.executable, "-c", script, str(out), "3"])
    assert first.returncode == 9 and not (out / "summary.json").exists()
    assert json.loads((out / "checkpoint.json").read_text())["state"]["generation"] == 3
    assert subprocess.run([sys.executable, "-c", script, str(out), "-1"]).returncode == 0
    resumed = json.loads((out / "summary.json").read_text())
    whole = run_ga(GAConfig(generations=12, seed=5), tmp_path / "whole", surrogate)
    assert resumed["generations"] == whole["generations"]
    assert resumed["final_population"] == whole["final_population"]


def test_resume_refuses_a_checkpoint_of_another_run(tmp_path):
    from railcosim.optimization.ga import CheckpointError

    run_ga(GAConfig(generations=2, seed=5), tmp_path, surrogate)
    with pytest.raises(CheckpointError, match="another run"):
        run_ga(GAConfig(generations=2, seed=6), tmp_path, surrogate, resume=True)


SHORT = ["simulation.duration_s=7.0", "simulation.settle_s=2.0"]


def _units_written_here() -> list[list[str]]:
    from railcosim.optimization import evaluation

    return [[str(p) for p in files.values()] for files in evaluation._WRITTEN.values()]


def test_evaluations_on_a_dask_local_cluster_match_the_serial_ones_and_are_cached(tmp_path):
    from distributed import Client, LocalCluster

    from railcosim.optimization.evaluation import Evaluator, FitnessCache, context_key
    from railcosim.common.paths import build_dir, scenarios_dir

    scenario = scenarios_dir() / "straight-80kmh.toml"
    genomes = [encode(40, 220, 40), encode(80, 40, 10)]
    with Evaluator(scenario, SHORT) as evaluate:
        serial = evaluate(genomes[:1])
    cache = FitnessCache(tmp_path / "fitness.sqlite", context_key(scenario, SHORT))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        with Evaluator(scenario, SHORT, cache, scheduler=client) as evaluate:
            first = evaluate(genomes)
            again = evaluate(genomes)
        written = client.run(_units_written_here)
    # the units reached the workers as bytes, written there once per worker, not read from our build
    assert any(written.values()) and all(len(sets) <= 1 for sets in written.values())
    build = str(build_dir())
    assert all(sorted(Path(p).name for p in paths) == ["AirSpring.fmu", "Bogie.fmu", "Carbody.fmu", "TrackContact.fmu"]
               and not any(p.startswith(build) for p in paths) for sets in written.values() for paths in sets)
    assert all(first[g]["simulated"] and "error" not in first[g] for g in genomes)
    # each says what its loop took, a part of the evaluation's time (benchmarks/ga.py's floor)
    assert all(0.0 < first[g]["stepping_s"] < first[g]["seconds"] for g in genomes)
    assert first[genomes[0]]["wz"] == serial[genomes[0]]["wz"]  # the same run, wherever it runs
    assert first[genomes[1]]["wz"] > first[genomes[0]]["wz"]    # set 6 rides worse than the normal set
    assert not any(again[g]["simulated"] for g in genomes) and again[genomes[1]]["wz"] == first[genomes[1]]["wz"]


def test_the_set_given_as_parameters_rides_as_the_unit_rebuilt_with_it(tmp_path):
    """An evaluation gives the genome's set to the one AirSpring unit as its parameters; the unit rebuilt with the
    set as its defaults (the evaluations' way before, and what --export writes) is the same unit to the bit: alone,
    on a sine, with no parameters given, and in the car, where the evaluation before gave it the set as well."""
    import math

    from fmpy import read_model_description

    from railcosim.common.paths import scenarios_dir
    from railcosim.fmi.build import build_unit, ensure_unit
    from railcosim.fmi.units import Unit
    from railcosim.optimization.evaluation import evaluate
    from railcosim.optimization.run import GARun

    genome = encode(80, 40, 10)  # Table 10's set 6, far from the scenario's own (40 mm, 2.2 m, 40 L)
    values = decode(genome).start_values()
    rebuilt = build_unit("AirSpring", tmp_path / "rebuilt", start_values=values)
    watched = ["f[3]", "f[2]", "airColumn.w", "airColumn.v"]
    runs = []
    for fmu, parameters in ((rebuilt, {}), (ensure_unit("AirSpring"), values), (ensure_unit("AirSpring"), {})):
        with Unit.open(fmu) as unit:
            unit.initialize(parameters)
            rows = []
            for k in range(400):  # 2 s of a 3 Hz, 5 mm vertical and 2 mm lateral sine, 5 ms steps
                w, t = 2 * math.pi * 3.0, 0.005 * k
                unit.set({"r_rel[3]": 0.005 * math.sin(w * t), "v_rel[3]": 0.005 * w * math.cos(w * t),
                          "r_rel[2]": 0.002 * math.sin(w * t), "v_rel[2]": 0.002 * w * math.cos(w * t)})
                unit.step(0.005)
                rows.append(list(unit.get(watched).values()))
            runs.append(np.array(rows))
    assert np.array_equal(runs[0], runs[1])  # the set as defaults, the set as parameters: the same bits
    assert not np.allclose(runs[0], runs[2], rtol=1e-3)  # and the set matters: the base's own defaults differ

    scenario = str(scenarios_dir() / "straight-80kmh.toml")
    given = evaluate(genome, scenario, SHORT)
    before = evaluate(genome, scenario, SHORT, units={"AirSpring": rebuilt})
    assert (given["wz"], given["wz_lateral"]) == (before["wz"], before["wz_lateral"])
    assert given["wz"] > evaluate(encode(40, 220, 40), scenario, SHORT)["wz"]  # set 6 rides worse than the normal set

    exported = GARun({"best_genome": genome}, tmp_path).export(tmp_path / "tuned" / "AirSpring-tuned.fmu")
    starts = {v.name: float(v.start) for v in read_model_description(str(exported), validate=True).modelVariables
              if v.name in values}
    assert starts == {k: float(v) for k, v in values.items()}


def test_a_failing_evaluation_is_recorded_not_fatal(tmp_path):
    from railcosim.optimization.evaluation import Evaluator
    from railcosim.common.paths import scenarios_dir

    # an integrator step too long for the fastest mode of Table 10's set 6 (80 mm, 0.4 m, 10 L), not for the
    # normal set's: that one individual's air springs refuse to initialise, twice, and it is recorded
    with Evaluator(scenarios_dir() / "straight-80kmh.toml", SHORT + ['air_spring."integrator.stepSize"=0.009'],
                   workers=2) as bad:
        out = bad([encode(80, 40, 10), encode(40, 220, 40)])
        assert "integrator.stepSize" in out[encode(80, 40, 10)]["error"] and "wz" in out[encode(40, 220, 40)]
        summary = run_ga(GAConfig(generations=1), tmp_path, bad)
    assert summary["failures"] and summary["best_wz"] is not None  # the run went on


def test_pareto_front_keeps_only_the_sets_nothing_beats(tmp_path):
    from railcosim.optimization.ga import pareto_front, run_pareto

    results = {encode(40, 220, 40): {"wz": 3.1}, encode(40, 220, 80): {"wz": 2.9}, encode(40, 220, 100): {"wz": 3.0},
               encode(40, 220, 20): {"wz": 3.3}}
    front = pareto_front(results)
    assert [round(p["volume_l"]) for p in front] == [20, 40, 80]
    result = run_pareto(GAConfig(generations=6, seed=3), [30.0, 100.0, 200.0], tmp_path, surrogate)
    wz = [p["wz"] for p in result["front"]]
    assert wz == sorted(wz, reverse=True)  # more volume, lower Wz, along the front
    assert result["limits"][0]["best_set"]["volume_l"] <= 30.0


def test_compare_sets_writes_the_papers_figures(tmp_path):
    from railcosim.cli import main
    from railcosim.common.paths import scenarios_dir

    out = tmp_path / "sets"
    assert main(["compare-sets", str(scenarios_dir() / "straight-80kmh.toml"), "--out", str(out), "--quiet",
                 "--set", "simulation.duration_s=8.0", "--set", "simulation.settle_s=2.0",
                 "--set", "rig.frequencies_hz=[1.0, 3.0, 6.0]"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    labels = [s["label"] for s in summary["sets"]]
    assert labels == ["normal (Table 10, 1)", "engineering", "GA optimum of the paper"]
    assert summary["sets"][0]["change_from_first"] == 0.0
    # the larger reservoirs move the loss-angle peak down in frequency, as the paper's Fig. 37
    assert summary["sets"][2]["peak_frequency_hz"] < summary["sets"][0]["peak_frequency_hz"]
    for name in ("psd_sets.png", "wz_sets.png", "loss_angle_sets.png"):
        assert (out / name).stat().st_size > 10000


def test_a_crashing_evaluation_is_recorded_not_fatal(tmp_path, monkeypatch):
    """A unit that dies of SIGSEGV in fmi2DoStep takes down its worker process, not the run; what the crashed
    workers had in the temporary folder (their units, the evaluation's folder) is removed with the pool."""
    import tempfile

    from lxml import etree

    from foreign import C_DIR
    from railcosim.fmi.build import ensure_unit, fmi_include_dir
    from railcosim.optimization.evaluation import Evaluator
    from railcosim.common.paths import scenarios_dir

    lib = tmp_path / "Carbody.so"
    subprocess.run(["cc", "-shared", "-fPIC", f"-I{fmi_include_dir()}", str(C_DIR / "crashing_unit.c"), "-o",
                    str(lib)], check=True)
    crashing = tmp_path / "CrashingCarbody.fmu"
    with zipfile.ZipFile(ensure_unit("Carbody")) as ours, zipfile.ZipFile(crashing, "w") as out:
        root = etree.fromstring(ours.read("modelDescription.xml"))
        root.find("CoSimulation").set("canInterpolateInputs", "false")  # it takes values only
        out.writestr("modelDescription.xml", etree.tostring(root, xml_declaration=True, encoding="UTF-8"))
        out.write(lib, "binaries/linux64/Carbody.so")
    scenario = tmp_path / "crashing.toml"
    scenario.write_text(f'extends = "{scenarios_dir() / "straight-80kmh.toml"}"\n\n'
                        f'[units.Carbody]\nfmu = "{crashing.name}"\n')
    private = tmp_path / "tmpdir"
    private.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(private))
    monkeypatch.setenv("TMPDIR", str(private))  # the spawned workers' too
    with Evaluator(scenario, SHORT, workers=2) as evaluate:
        out = evaluate([encode(40, 220, 40), encode(80, 40, 10)])
    assert all("crashed its worker process" in r["error"] for r in out.values()), out
    from railcosim.fmi import units

    kept = {e.directory for e in units._UNPACKED.values()}  # this process's own, reused, removed at its exit
    assert [p for p in private.iterdir() if p not in kept] == []


def test_an_evaluator_that_a_script_leaves_open_leaves_no_folder(tmp_path):
    """A script that uses an Evaluator without `with` or close(): its workers' temporary folder is removed when
    the Evaluator is dropped, and at the script's exit where it is not."""
    private = tmp_path / "tmpdir"
    private.mkdir()
    script = f"""
import gc, os
from railcosim.optimization.evaluation import Evaluator
from railcosim.optimization.genome import encode
from railcosim.common.paths import scenarios_dir
dropped = Evaluator(scenarios_dir() / "straight-80kmh.toml", {SHORT!r})
assert "error" not in dropped([encode(40, 220, 40)])[encode(40, 220, 40)]
folder = dropped._tmp
del dropped
gc.collect()
assert not os.path.exists(folder), folder
kept = Evaluator(scenarios_dir() / "straight-80kmh.toml", {SHORT!r})
assert "error" not in kept([encode(80, 40, 10)])[encode(80, 40, 10)]
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "TMPDIR": str(private)})
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in private.iterdir()) == []


def test_a_swapped_air_spring_is_said_to_be_left_out_of_the_evaluations(tmp_path, caplog):
    """The genome is the parameters of this package's AirSpring: a scenario that swaps the unit is told so."""
    from railcosim.common.paths import scenarios_dir
    from railcosim.fmi.build import ensure_unit
    from railcosim.optimization.evaluation import Evaluator

    (tmp_path / "MyAirSpring.fmu").write_bytes(ensure_unit("AirSpring").read_bytes())
    for name, swap in (("ours.toml", ""), ("swapped.toml", '\n[units.AirSpring]\nfmu = "MyAirSpring.fmu"\n')):
        (tmp_path / name).write_text(f'extends = "{scenarios_dir() / "straight-80kmh.toml"}"\n{swap}')
        caplog.clear()
        Evaluator(tmp_path / name, SHORT).close()
        said = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
        assert said == ([] if not swap else [f"{tmp_path / name}: the GA tunes the parameters of this package's "
                                             "AirSpring unit; the scenario's [units.AirSpring] is not used in its "
                                             "evaluations"])


def test_the_cache_key_follows_a_swapped_units_content(tmp_path):
    from railcosim.fmi.build import ensure_unit
    from railcosim.optimization.evaluation import context_key
    from railcosim.common.paths import scenarios_dir

    fmu = tmp_path / "MyCarbody.fmu"
    fmu.write_bytes(ensure_unit("Carbody").read_bytes())
    scenario = tmp_path / "swapped.toml"
    scenario.write_text(f'extends = "{scenarios_dir() / "straight-80kmh.toml"}"\n\n'
                        f'[units.Carbody]\nfmu = "{fmu.name}"\n')
    before = context_key(scenario, SHORT)
    assert context_key(scenario, SHORT) == before
    with zipfile.ZipFile(fmu, "a") as zf:  # the same path, other content: cached fitness must not be reused
        zf.writestr("documentation/changed.txt", "another build")
    assert context_key(scenario, SHORT) != before


@pytest.mark.parametrize("generations", [2, 3, 7])
def test_the_ga_plot_counts_generations_in_whole_numbers(generations):
    import matplotlib.pyplot as plt

    from railcosim.common.plots import ga_figure

    summary = {"simulations_run": 10, "fitness_requests": 12,
               "generations": [{"generation": g, "mean_fitness": 0.5 + 0.01 * g, "best_fitness": 0.6 + 0.01 * g,
                                "best_wz": 3.1 - 0.01 * g} for g in range(generations)]}
    fig = ga_figure(summary)
    fig.canvas.draw()
    lo, hi = fig.axes[1].get_xlim()
    ticks = [t for t in fig.axes[1].get_xticks() if lo <= t <= hi]
    assert ticks and all(float(t).is_integer() for t in ticks), ticks
    plt.close(fig)
