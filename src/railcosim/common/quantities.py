"""Physical quantities in scenario files: ``"40 mm"``, ``"80 L"``, ``"4.2 bar"``, ``"150 kN/m"``, converted to the SI
unit a unit's variable declares, or refused when the dimension differs (a length given in kg).

Unit strings are products of powers of named units, with ``.`` between factors and at most one ``/``: ``N.s/m``,
``kg.m2``, ``m/s2``, as the modelDescriptions write them. Prefixes: G M k h c m u (and µ) n.
"""

from __future__ import annotations

import math
import re

__all__ = ["QuantityError", "dimension", "base_exponents", "to_si"]

# name -> (factor to SI, exponents of kg, m, s, K, rad)
_UNITS = {
    "m": (1.0, (0, 1, 0, 0, 0)), "g": (1e-3, (1, 0, 0, 0, 0)), "s": (1.0, (0, 0, 1, 0, 0)),
    "K": (1.0, (0, 0, 0, 1, 0)), "rad": (1.0, (0, 0, 0, 0, 1)), "deg": (math.pi / 180, (0, 0, 0, 0, 1)),
    "N": (1.0, (1, 1, -2, 0, 0)), "Pa": (1.0, (1, -1, -2, 0, 0)), "bar": (1e5, (1, -1, -2, 0, 0)),
    "J": (1.0, (1, 2, -2, 0, 0)), "W": (1.0, (1, 2, -3, 0, 0)), "Hz": (1.0, (0, 0, -1, 0, 0)),
    "L": (1e-3, (0, 3, 0, 0, 0)), "l": (1e-3, (0, 3, 0, 0, 0)), "h": (3600.0, (0, 0, 1, 0, 0)),
    "min": (60.0, (0, 0, 1, 0, 0)), "1": (1.0, (0, 0, 0, 0, 0)),
}
_PREFIXES = {"G": 1e9, "M": 1e6, "k": 1e3, "h": 1e2, "c": 1e-2, "m": 1e-3, "u": 1e-6, "µ": 1e-6, "n": 1e-9}
_BASE_NAMES = ("kg", "m", "s", "K", "rad")


class QuantityError(ValueError):
    """A quantity that cannot be read, or that has the wrong dimension."""


def _factor(symbol: str) -> tuple[float, tuple[int, ...]]:
    if symbol == "1":
        return _UNITS["1"]
    m = re.fullmatch(r"([^\d-]+)(-?\d*)", symbol)
    if not m:
        raise QuantityError(f"'{symbol}' is not a unit")
    name, power = m.group(1), int(m.group(2) or 1)
    if name == "kg":
        scale, dims = 1.0, _UNITS["g"][1]
    elif name in _UNITS:
        scale, dims = _UNITS[name]
    elif name[:1] in _PREFIXES and name[1:] in _UNITS:
        scale, dims = _PREFIXES[name[:1]] * _UNITS[name[1:]][0], _UNITS[name[1:]][1]
    else:
        raise QuantityError(f"'{name}' is not a unit this tool knows ({', '.join(sorted(_UNITS))}, with prefixes)")
    return scale ** power, tuple(d * power for d in dims)


def _parse(unit: str) -> tuple[float, tuple[int, ...]]:
    numerator, _, denominator = unit.strip().partition("/")
    if "/" in denominator:
        raise QuantityError(f"'{unit}' has more than one '/'")
    scale, dims = 1.0, (0, 0, 0, 0, 0)
    for sign, part in ((1, numerator), (-1, denominator)):
        for symbol in filter(None, part.replace("*", ".").split(".")):
            s, d = _factor(symbol.strip())
            scale *= s ** sign
            dims = tuple(a + sign * b for a, b in zip(dims, d))
    return scale, dims


def dimension(unit: str) -> tuple[int, ...]:
    """Exponents of kg, m, s, K, rad of *unit*."""
    return _parse(unit)[1]


def base_exponents(unit: str) -> dict[str, int]:
    """The SI base-unit exponents of *unit* (SSP's ssc:BaseUnit), e.g. N -> {kg: 1, m: 1, s: -2}; {} if unknown."""
    try:
        scale, dims = _parse(unit)
    except QuantityError:
        return {}
    if scale != 1.0:
        return {}
    return {name: d for name, d in zip(_BASE_NAMES, dims) if d}


def to_si(text: str, unit: str) -> float:
    """The value of *text* (``"40 mm"``) in *unit* (the SI unit a variable declares, ``"m"``)."""
    m = re.fullmatch(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*", text)
    if not m:
        raise QuantityError(f"'{text}' is not a number with a unit, e.g. \"40 mm\"")
    value, given = float(m.group(1)), m.group(2) or "1"
    scale, dims = _parse(given)
    target_scale, target = _parse(unit)
    if dims != target:
        raise QuantityError(f"'{text}' has the dimension of {given}, not of {unit}")
    return value * scale / target_scale
