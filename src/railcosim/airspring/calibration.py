"""Anchor the Presthus estimate (eqs. (6)-(9)) to the tested air spring (Figs. 12-14).

The paper estimates M, Kez, Kvz and Cz from the geometry of Table 2 and then tunes them to the test. Here the same
is done in the open: at the reference geometry, ``effectiveAreaSlope`` (dAe/dz) is solved so that eq. (7) gives the
tested Kez, and the factors ``calibration.M``, ``calibration.Kvz``, ``calibration.Cz`` are the ratios tested /
estimated. Away from the reference, the equations carry the geometry's effect (the GA's pipe and reservoir), the
factors keep the tested level. See docs/air_spring.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from scipy.optimize import brentq

from railcosim.fmi.units import Unit

__all__ = ["Calibration", "calibrate", "UNCALIBRATED"]

FACTORS = ("calibration.M", "calibration.Kvz", "calibration.Cz")
# eqs. (6)-(9) as printed
UNCALIBRATED = {name: 1.0 for name in FACTORS}


@dataclass
class Calibration:
    effective_area_slope: float
    factors: dict[str, float]
    estimate: dict[str, float]   # eqs. (6)-(9) at the reference, factors 1
    tested: dict[str, float]

    def as_parameters(self) -> dict[str, float]:
        return {"effectiveAreaSlope": self.effective_area_slope, **self.factors}


def calibrate(fmu: str | Path, parameters: dict, reference: dict) -> Calibration:
    """Solve dAe/dz and the three factors for *parameters* (the scenario's air spring) at the *reference* geometry.

    The tested values are the unit's ``tested.*`` parameters (Fig. 12 by default, or as the scenario sets them)."""
    base = {k: v for k, v in parameters.items() if k not in FACTORS and k != "effectiveAreaSlope"}
    base.update(reference)
    base.update(UNCALIBRATED)
    base["useTestedSet"] = False
    with Unit.open(fmu, instance_name="calibration") as unit:
        def estimate(slope: float) -> dict[str, float]:
            unit.reset()
            unit.initialize({**base, "effectiveAreaSlope": slope})
            return unit.get(["M", "Kez", "Kvz", "Cz"])

        unit.initialize(base)
        tested = {k: v for k, v in unit.get(["tested.M", "tested.Kez", "tested.Kvz", "tested.Cz"]).items()}
        tested = {k.split(".")[1]: v for k, v in tested.items()}
        # Kez grows with dAe/dz; the gas stiffness n p0 Ae^2/V + pg dAe/dz must stay positive, which bounds it below
        g = unit.get(["polytropicIndex", "pressure", "ambientPressure", "effectiveArea", "bagVolume",
                      "reservoirVolume"])
        pg = g["pressure"] - g["ambientPressure"]
        low = -0.999 * g["polytropicIndex"] * g["pressure"] * g["effectiveArea"] ** 2 / (
            (g["bagVolume"] + g["reservoirVolume"]) * pg)
        high = 1.0
        while estimate(high)["Kez"] < tested["Kez"]:
            high *= 2
            if high > 1e3:
                raise ValueError(f"no dAe/dz gives the tested Kez = {tested['Kez']:.6g} N/m with these parameters")
        try:
            slope = brentq(lambda s: estimate(s)["Kez"] - tested["Kez"], low, high, xtol=1e-12)
        except ValueError:
            raise ValueError(f"no dAe/dz in [{low:.3g}, {high:.3g}] m2/m gives the tested Kez = "
                             f"{tested['Kez']:.6g} N/m with these parameters") from None
        est = estimate(slope)
    factors = {f"calibration.{k}": tested[k] / est[k] for k in ("M", "Kvz", "Cz")}
    return Calibration(effective_area_slope=slope, factors=factors, estimate=est, tested=tested)
