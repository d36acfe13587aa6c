"""EN 12299 and ISO 2631-1 comfort: the frequency weightings against the standards' tabulated factors, and N_MV
and the total value against their definitions on signals whose answer is known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from railcosim.comfort.en12299 import iso2631_comfort, mean_comfort, nmv_scale, weight, weighting_response

# ISO 8041-1:2017 Annex B, Table B.1: Wb at the exact one-third-octave frequencies 10^(n/10) Hz, n = -10 ... 26
# (transcribed in jmrplens/phonometry, tests/reference_data/vibration.py, checked there against the table's dB column)
WB = [0.02494, 0.03941, 0.06198, 0.09645, 0.1464, 0.2113, 0.2800, 0.3347, 0.3666, 0.3808, 0.3853, 0.3864, 0.3916,
      0.4168, 0.4960, 0.6653, 0.8850, 1.026, 1.054, 1.026, 0.9745, 0.9042, 0.8144, 0.7088, 0.5973, 0.4906, 0.3950,
      0.3118, 0.2389, 0.1734, 0.1154, 0.06929, 0.03818, 0.01999, 0.01020, 0.005154, 0.002591]

# ISO 2631-1:1997 Tables 3 and 4: factors x 1000 at the nominal one-third-octave frequencies 0.1 ... 80 Hz
NOMINAL = [0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10,
           12.5, 16, 20, 25, 31.5, 40, 50, 63, 80]
ISO2631 = {
    "Wk": [31.2, 48.6, 79.0, 121, 182, 263, 352, 418, 459, 477, 482, 484, 494, 531, 631, 804, 967, 1039, 1054, 1036,
           988, 902, 768, 636, 513, 405, 314, 246, 186, 132],
    "Wd": [62.4, 97.3, 158, 243, 365, 530, 713, 853, 944, 992, 1011, 1008, 968, 890, 776, 642, 512, 409, 323, 253,
           None, 161, 125, 100, 80.0, 63.2, 49.4, 38.8, 29.5, 21.1],
    "Wc": [62.4, 97.2, 158, 243, 364, 527, 708, 843, 929, 972, 991, 1000, 1007, 1012, 1017, 1022, 1024, 1013, 974,
           891, 776, 647, 512, 409, 325, 256, 199, 156, 118, 84.4],
}
# Wd at 10 Hz is left out: the reproduction at hand gives 212, which its own neighbours contradict (above 2 Hz Wd
# falls as 1/f: 253 at 8 Hz gives 202 at 10 Hz, and 202 x 0.8 = 161 at 12.5 Hz, as tabulated)


def test_wb_matches_iso_8041_table_b1():
    f = 10.0 ** (np.arange(-10, 27) / 10.0)
    gain = np.abs(weighting_response("Wb", f))
    np.testing.assert_allclose(gain, WB, rtol=1e-3)  # the table's four significant figures


@pytest.mark.parametrize("name", sorted(ISO2631))
def test_weightings_match_iso_2631_1_tables(name):
    pairs = [(f, v) for f, v in zip(NOMINAL, ISO2631[name]) if v is not None]
    f = np.array([p[0] for p in pairs])
    gain = np.abs(weighting_response(name, f)) * 1000
    np.testing.assert_allclose(gain, [p[1] for p in pairs], rtol=5e-3)  # three significant figures


def test_iso_8041_reference_values_at_100_rad_s():
    f = 100.0 / (2 * math.pi)
    assert abs(weighting_response("Wb", f)) == pytest.approx(0.8126, abs=5e-5)
    assert abs(weighting_response("Wd", f)) == pytest.approx(0.1261, abs=5e-5)
    assert abs(weighting_response("Wc", f)) == pytest.approx(0.5145, abs=5e-5)


def test_weighting_a_sine_scales_it_by_the_gain():
    fs, f0 = 200.0, 5.0
    t = np.arange(0, 20.0, 1 / fs)
    a = 0.3 * np.sin(2 * np.pi * f0 * t)
    w = weight(a, fs, "Wb")
    middle = slice(int(2 * fs), int(18 * fs))  # away from the record's ends
    assert np.sqrt(np.mean(w[middle] ** 2)) == pytest.approx(0.3 / math.sqrt(2) * abs(weighting_response("Wb", f0)),
                                                             rel=2e-3)


def test_n_mv_of_steady_sines():
    fs = 200.0
    t = np.arange(0, 60.0, 1 / fs)
    y = 0.2 * np.sin(2 * np.pi * 1.0 * t)
    z = 0.4 * np.sin(2 * np.pi * 6.3 * t)
    r = mean_comfort(fs, y=y, z=z)
    ay = 0.2 / math.sqrt(2) * abs(weighting_response("Wd", 1.0))
    az = 0.4 / math.sqrt(2) * abs(weighting_response("Wb", 6.3))
    assert r["blocks"] == 12
    assert r["a_p95_m_s2"]["y"] == pytest.approx(ay, rel=0.02)  # the first and last blocks feel the record's ends
    assert r["n_mv"] == pytest.approx(6 * math.hypot(ay, az), rel=0.02)
    assert r["rating"] == nmv_scale(r["n_mv"])
    iso = iso2631_comfort(fs, y=y, z=z)
    assert iso["a_v_m_s2"] == pytest.approx(math.hypot(ay, 0.4 / math.sqrt(2) * abs(weighting_response("Wk", 6.3))),
                                            rel=0.02)


def test_n_mv_scale_words():
    assert nmv_scale(0.9) == "very comfortable"
    assert nmv_scale(1.5) == "comfortable"
    assert nmv_scale(4.5) == "uncomfortable"
    assert nmv_scale(6.0) == "very uncomfortable"


def test_a_record_shorter_than_a_block_is_refused():
    with pytest.raises(ValueError, match="shorter than one 5 s block"):
        mean_comfort(200.0, z=np.zeros(100) + np.sin(np.arange(100)))
