"""The paper's 20-bit genome of the air suspension set, eqs. (15)-(17): 6 bits pipe diameter, 7 bits pipe length,
7 bits reservoir volume, in that order, most significant bit first.

    d_s  = 20 + n * 60/63  mm   (n of 6 bits)
    l_s  = 40 + n * 760/127 cm  (n of 7 bits)
    V_r0 = 10 + n * 190/127 L   (n of 7 bits)

Table 11's checks: 011010 -> 44.8 mm, 1100110 -> 650.4 cm, 1101111 -> 176.1 L.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["FIELDS", "AirSuspensionSet", "decode", "encode", "TABLE_10"]

# name, bits, offset, span, unit factor to SI
FIELDS = (("pipeDiameter", 6, 20.0, 60.0, 1e-3), ("pipeLength", 7, 40.0, 760.0, 1e-2),
          ("reservoirVolume", 7, 10.0, 190.0, 1e-3))
BITS = sum(f[1] for f in FIELDS)


@dataclass(frozen=True)
class AirSuspensionSet:
    """A decoded genome: pipe diameter (mm), pipe length (cm), reservoir volume (L), as the paper gives them."""

    diameter_mm: float
    length_cm: float
    volume_l: float

    def start_values(self) -> dict[str, float]:
        """The AirSpring parameters of this set, SI."""
        return {"pipeDiameter": self.diameter_mm * 1e-3, "pipeLength": self.length_cm * 1e-2,
                "reservoirVolume": self.volume_l * 1e-3}

    def label(self) -> str:
        return f"{self.diameter_mm:.1f} mm, {self.length_cm / 100:.3f} m, {self.volume_l:.1f} L"


def _check(genome: str) -> str:
    if len(genome) != BITS or set(genome) - {"0", "1"}:
        raise ValueError(f"genome {genome!r}: expected {BITS} bits of 0 and 1")
    return genome


def decode(genome: str) -> AirSuspensionSet:
    _check(genome)
    values, at = [], 0
    for _, bits, offset, span, _ in FIELDS:
        n = int(genome[at:at + bits], 2)
        values.append(offset + n * span / (2 ** bits - 1))
        at += bits
    return AirSuspensionSet(*values)


def encode(diameter_mm: float, length_cm: float, volume_l: float) -> str:
    """The genome nearest to a set (each field rounded to its grid and clipped to its range)."""
    out = []
    for value, (_, bits, offset, span, _) in zip((diameter_mm, length_cm, volume_l), FIELDS):
        top = 2 ** bits - 1
        n = min(top, max(0, round((value - offset) * top / span)))
        out.append(format(n, f"0{bits}b"))
    return "".join(out)


# the initial population of the paper: Table 10 (d mm, l cm, V L)
TABLE_10 = ((40, 220, 40), (68, 648, 55), (20, 200, 80), (56, 344, 30), (32, 192, 48), (80, 40, 10))
