"""Regenerate the figures and tables of docs/air_spring.md: python docs/make_air_spring_figures.py

Runs the rig scenarios of the paper's sweeps, the amplitude study and the parameter table; writes PNGs into
docs/figures/ and prints the tables as Markdown."""

from __future__ import annotations

import math
import shutil
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from railcosim.fmi.build import ensure_unit  # noqa: E402
from railcosim.airspring.calibration import UNCALIBRATED  # noqa: E402
from railcosim.common.paths import scenarios_dir  # noqa: E402
from railcosim.airspring.rig import RigSettings, calculated_parameters, frequency_response, rig_job, run_rig_scenario  # noqa: E402
from railcosim.scenario.files import load_scenario, unit_parameters  # noqa: E402

FIGURES = Path(__file__).parent / "figures"
PAPER = {5: (15.7, 14.5), 80: (48.1, 4.0)}


def sweeps(fmu):
    for name in ("reservoir-volume", "pipe-diameter", "pipe-length"):
        with tempfile.TemporaryDirectory() as tmp:
            run_rig_scenario(load_scenario(scenarios_dir() / f"airspring-{name}.toml"), tmp, fmu=fmu,
                             show_progress=False)
            shutil.copyfile(Path(tmp) / "rig_vertical.png", FIGURES / f"rig_{name}.png")
    with tempfile.TemporaryDirectory() as tmp:
        run_rig_scenario(load_scenario(scenarios_dir() / "airspring-normal.toml"), tmp, fmu=fmu, show_progress=False)
        shutil.copyfile(Path(tmp) / "rig_lateral.png", FIGURES / "rig_normal_lateral.png")


def amplitude_study(fmu):
    job = rig_job(load_scenario(scenarios_dir() / "airspring-reservoir-volume.toml"))
    volumes = {round(p["reservoirVolume"] * 1e3): p for _, p in job.configurations}
    freqs = np.concatenate([np.arange(0.5, 10, 0.25), np.arange(10, 25.01, 0.5)])
    rows = []
    for amp in (2.0, 3.0, 4.0, 5.0, 6.0):
        s = RigSettings(amplitude=amp * 1e-3, frequencies=freqs)
        row = {"amp": amp, "zero": frequency_response(fmu, volumes[0], s).loss_angle.max()}
        for litres in (5, 80):
            c = frequency_response(fmu, volumes[litres], s)
            row[litres] = (c.peak_loss_angle_deg, c.peak_frequency_hz)
        tested = frequency_response(fmu, {"useTestedSet": True}, s)
        row["tested"] = (tested.peak_loss_angle_deg, tested.peak_frequency_hz)
        rows.append(row)
    print("| amplitude (mm) | 0 L max loss angle (deg) | 5 L peak (deg @ Hz) | 80 L peak (deg @ Hz) | "
          "tested set of Fig. 12 (deg @ Hz) |")
    print("|---|---|---|---|---|")
    for r in rows:
        cells = [f"{r[v][0]:.1f} @ {r[v][1]:.2f} ({r[v][0] / PAPER[v][0] - 1:+.0%}, {r[v][1] / PAPER[v][1] - 1:+.0%})"
                 for v in (5, 80)]
        print(f"| {r['amp']:g} | {r['zero']:.2f} | {cells[0]} | {cells[1]} | {r['tested'][0]:.1f} @ "
              f"{r['tested'][1]:.2f} |")
    fig, ax = plt.subplots(figsize=(6.5, 4))
    amps = [r["amp"] for r in rows]
    for v, m in ((5, "o"), (80, "s")):
        ax.plot(amps, [100 * (r[v][0] / PAPER[v][0] - 1) for r in rows], "-" + m, label=f"{v} L, angle")
        ax.plot(amps, [100 * (r[v][1] / PAPER[v][1] - 1) for r in rows], "--" + m, label=f"{v} L, frequency")
    ax.axhspan(-30, 30, color="g", alpha=0.08, label="within 30 %")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel("rig amplitude (mm)")
    ax.set_ylabel("model / paper - 1 (%)")
    ax.set_title("Quoted peaks of Figs. 21-22 against the rig amplitude")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(FIGURES / "amplitude_study.png", dpi=120)
    plt.close(fig)


def parameter_table(fmu):
    scenario = load_scenario(scenarios_dir() / "airspring-normal.toml")
    params = unit_parameters(scenario, "air_spring", "AirSpring")
    reference = unit_parameters(scenario, "calibration.reference", "AirSpring")
    plain = {**params, **UNCALIBRATED}
    rows = {
        "eqs. (6)-(9), Table 2 geometry (3.2 m, 41.6 mm, 40 L)": calculated_parameters(fmu, {**plain, **reference}),
        "eqs. (6)-(9), normal set (2.2 m, 40 mm, 40 L)": calculated_parameters(fmu, plain),
        "calibrated, normal set (the default unit)": calculated_parameters(fmu, params),
        "paper, Fig. 12 (tested set)": calculated_parameters(fmu, {"useTestedSet": True}),
    }
    print("| set | M (kg) | Kez (N/mm) | Kvz (N/mm) | Cz,1.8 (kN (s/m)^1.8) | sqrt(Kvz/M)/2pi (Hz) |")
    print("|---|---|---|---|---|---|")
    for label, c in rows.items():
        print(f"| {label} | {c['M']:.1f} | {c['Kez'] / 1e3:.1f} | {c['Kvz'] / 1e3:.1f} | {c['Cz'] / 1e3:.3f} | "
              f"{math.sqrt(c['Kvz'] / c['M']) / (2 * math.pi):.2f} |")


if __name__ == "__main__":
    FIGURES.mkdir(exist_ok=True)
    unit = ensure_unit("AirSpring")
    parameter_table(unit)
    print()
    amplitude_study(unit)
    sweeps(unit)
