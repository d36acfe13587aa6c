"""railcosim compare: the metrics, the alignment, the report, and bad records refused with nothing written."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from railcosim.cli import main
from railcosim.measure.compare import band_errors, band_powers, channel_metrics
from railcosim.common.paths import scenarios_dir

MAP = scenarios_dir() / "measured-80kmh.toml"
RECORD = Path(__file__).resolve().parents[1] / "data" / "measurements" / "ride-test-80kmh.csv"


def test_theil_split_and_cross_correlation_of_known_signals():
    fs = 200.0
    t = np.arange(0, 20, 1 / fs)
    rng = np.random.default_rng(0)
    m = np.sin(2 * np.pi * 2.0 * t) + 0.3 * rng.standard_normal(t.size)
    s = 0.5 * np.roll(m, 10) + 0.1  # half the amplitude, 50 ms late, an offset
    out = channel_metrics(m, s, fs)
    assert sum(out["theil_split"].values()) == pytest.approx(1.0, abs=1e-9)
    assert out["theil_split"]["bias"] == pytest.approx(0.01 / out["rms_error_m_s2"] ** 2, rel=0.05)
    assert out["xcorr_lag_s"] == pytest.approx(0.05, abs=1 / fs)
    assert out["xcorr_max"] > 0.95
    # half the amplitude is -6 dB in every band that holds the signal
    e = np.array(out["band_error_db"])
    band_2hz = int(np.argmin(np.abs(10 ** (np.arange(-3, 19) / 10) - 2.0)))
    assert e[band_2hz] == pytest.approx(-6.0, abs=0.3)


def test_band_powers_add_up_to_the_variance():
    fs = 200.0
    x = np.random.default_rng(1).standard_normal(8000)
    from scipy.signal import butter, sosfilt

    x = sosfilt(butter(4, [1.0, 30.0], btype="band", fs=fs, output="sos"), x)
    assert band_powers(x, fs).sum() == pytest.approx(np.var(x), rel=0.05)
    assert np.all(band_errors(band_powers(x, fs), band_powers(x, fs)) == 0.0)


def test_compare_finds_the_start_and_writes_the_report(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", str(MAP), str(RECORD), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    record = summary["measurements"][0]
    # the example record starts 0.74 s after start_s (tools/make_example_measurement.py: 5 + 0.37 * 2 s)
    assert record["offset_s"] == pytest.approx(5.74, abs=0.006)
    assert record["speed_kmh"] == pytest.approx(80.0, abs=0.1)
    assert summary["overall_error_db"] > 1.0
    worst = summary["worst_cells"][0]
    assert worst["channel"] == "floor_mid_z" and abs(worst["error_db"]) > 10
    for name in ("report.html", "error_map.png", "psd_ride-test-80kmh.png", "wz_ride-test-80kmh.png"):
        assert (out / name).is_file(), name
    html = (out / "report.html").read_text()
    assert "Where the model fails" in html and "Theil U" in html
    assert math.isfinite(summary["wz"]["vertical"]["measured"])


def _bad(tmp_path: Path, change) -> Path:
    lines = RECORD.read_text().splitlines()
    lines = change(lines)
    p = tmp_path / "bad.csv"
    p.write_text("\n".join(lines) + "\n")
    return p


@pytest.mark.parametrize("change, words", [
    (lambda ls: ls[:500] + ls[600:], ["gap of 0.5", "lines 500-501"]),
    (lambda ls: ls[:300] + [ls[300].replace(ls[300].split(",")[2], "nan", 1)] + ls[301:],
     ["floor_mid_z", "line 301"]),
    (lambda ls: [ls[0].replace("floor_mid_z [m/s2]", "floor_mid_z [m/s]")] + ls[1:], ["floor_mid_z", "velocity"]),
    (lambda ls: [ls[0].replace("floor_mid_z", "floor_centre_z")] + ls[1:], ["floor_mid_z", "floor_centre_z"]),
    (lambda ls: ls[:200] + [ls[200]] + ls[200:], ["duplicated time stamp", "lines 201 and 202"]),
])
def test_a_bad_record_is_refused_by_name_and_nothing_is_written(tmp_path, capsys, change, words):
    out = tmp_path / "cmp"
    assert main(["compare", str(MAP), str(_bad(tmp_path, change)), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "bad.csv" in err
    for w in words:
        assert w in err, err
    assert not out.exists()


def test_the_noise_floor_is_the_sensors_white_noise():
    """compare.noise_floor reads the white noise's PSD (2 sigma^2 / fs, one-sided) from the part of the spectrum
    above the car's dynamics, where the record holds more than the model."""
    import numpy as np

    from railcosim.measure.compare import noise_floor

    fs, sigma = 200.0, 0.05
    t = np.arange(int(40 * fs)) / fs
    motion = np.sin(2 * np.pi * 1.2 * t) + 0.3 * np.sin(2 * np.pi * 9.0 * t)
    noise = sigma * np.random.default_rng(0).standard_normal(t.size)
    assert noise_floor(motion + noise, motion, fs) == pytest.approx(2 * sigma ** 2 / fs, rel=0.1)
    assert noise_floor(motion, motion, fs) == 0.0  # the model has all there is
