"""Write the example ride-test record of docs/measurements.md: data/measurements/ride-test-80kmh.csv.

The record is synthetic. A truth model, the flagship with one effect the baseline lacks and a few parameters a
little off, is simulated along the flagship's track, with 3 % sensor noise and a start the alignment has to find.
The walk-through does not name the effect until the diagnosis finds it; it is written here, in the truth model.

    python tools/make_example_measurement.py
"""

from __future__ import annotations

from pathlib import Path

from railcosim.common.paths import build_dir
from railcosim.scenario.files import load_scenario
from railcosim.measure.synthetic import synthesize

ROOT = Path(__file__).resolve().parents[1]
TRUTH = f'''title = "truth model of the example ride test"
extends = "{ROOT / 'scenarios' / 'measured-80kmh.toml'}"

[effects]
carbody_bending = {{ frequency = "11.3 Hz", damping = 0.035 }}

[carbody]
mass = 33970.0               # 2.5 % heavier than the model's

[bogie]
"primary.kz" = 662287.0      # 3 % softer
'''


def main() -> None:
    truth = build_dir() / "example-truth.toml"
    truth.parent.mkdir(parents=True, exist_ok=True)
    truth.write_text(TRUTH)
    out = synthesize(load_scenario(truth), ROOT / "data" / "measurements" / "ride-test-80kmh.csv", duration_s=20.0,
                     noise=0.03, seed=7)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
