"""Does a user's FMU fit where one of ours sits? The ports a system needs of a unit, checked against another FMU.

A unit of the car can be swapped for any FMI 2.0 Co-Simulation FMU (``[units.<Name>]`` in a scenario). Before a run,
``check_interface`` compares what the car's connections and derived parameters need of that unit (our
modelDescription says: name, causality, variability, type, unit) with what the other FMU declares, and lists every
mismatch at once, in words, so that one fix round suffices.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

__all__ = ["Need", "InterfaceError", "needs_of", "check_interface"]

# what may stand where a variable of this causality is needed
ACCEPTED_CAUSALITY = {
    "input": ("input",),
    "output": ("output",),
    "parameter": ("parameter",),
    "calculatedParameter": ("calculatedParameter", "parameter", "output"),  # a value we read once
}
ACCEPTED_VARIABILITY = {
    "input": ("continuous", "discrete"),
    "output": ("continuous", "discrete"),
    "parameter": ("fixed", "tunable"),
    "calculatedParameter": ("fixed", "tunable", "constant", "continuous", "discrete"),
}


def _a(word: str) -> str:
    return f"an {word}" if word[:1].lower() in "aeiou" else f"a {word}"


class InterfaceError(ValueError):
    """A swapped unit does not fit: every mismatch, one per line."""


@dataclass(frozen=True)
class Need:
    """A variable the system needs of a unit, as our modelDescription declares it, and why it is needed."""

    name: str
    causality: str
    type: str
    unit: str | None
    why: str


def needs_of(unit: str, uses: dict[str, str]) -> list[Need]:
    """The needs of our *unit* for *uses* (variable name -> why: the connection or the derivation that uses it)."""
    from railcosim.fmi.build import read_unit

    declared = {v.name: v for v in read_unit(unit).variables}
    needs = []
    for name, why in uses.items():
        v = declared[name]  # the system is built from our XML: a name it uses that we lack is our bug
        needs.append(Need(name, v.causality, v.type, v.unit, why))
    return needs


def check_interface(fmu: str | Path, needs: list[Need], parameters: dict[str, object] | None = None) -> list[str]:
    """Every mismatch between *fmu* and *needs* (and the *parameters* a scenario gives it), in words; [] if it fits."""
    from fmpy import read_model_description

    from railcosim.fmi.validate import refusals_before_loading

    fmu = Path(fmu)
    refused = refusals_before_loading(fmu)  # before any parser reads it: a hostile archive or XML stops here
    if refused:
        return [f"{fmu.name} is refused: " + "; ".join(refused)]
    try:
        md = read_model_description(str(fmu), validate=True)
    except Exception as e:  # not a zip, no modelDescription.xml, schema errors: nothing else can be checked
        return [f"{fmu.name} is not a valid FMI 2.0 FMU: {e}"]
    problems = []
    if md.fmiVersion != "2.0":
        problems.append(f"{fmu.name} is FMI {md.fmiVersion}; FMI 2.0 is needed")
    if md.coSimulation is None:
        problems.append(f"{fmu.name} has no Co-Simulation interface (<CoSimulation>)")
    theirs = {v.name: v for v in md.modelVariables}
    for need in needs:
        v = theirs.get(need.name)
        what = f"'{need.name}' ({need.why})"
        if v is None:
            import difflib

            close = difflib.get_close_matches(need.name, list(theirs), n=1)
            hint = f"; it has '{close[0]}'" if close else ""
            problems.append(f"{what}: missing{hint}; expected {_a(need.causality)} {need.type}"
                            + (f" in {need.unit}" if need.unit else ""))
            continue
        if v.causality not in ACCEPTED_CAUSALITY[need.causality]:
            problems.append(f"{what}: is {_a(v.causality)}, expected {_a(need.causality)}")
        if v.variability not in ACCEPTED_VARIABILITY[need.causality]:
            problems.append(f"{what}: is {v.variability}, expected "
                            + " or ".join(ACCEPTED_VARIABILITY[need.causality]))
        if v.type != need.type:
            problems.append(f"{what}: is {_a(v.type)}, expected {_a(need.type)}")
        if need.unit and (v.unit or v.declaredType and v.declaredType.unit) != need.unit:
            have = v.unit or (v.declaredType.unit if v.declaredType else None)
            problems.append(f"{what}: " + (f"is in {have}" if have else "declares no unit")
                            + f", expected {need.unit}")
    for name, value in (parameters or {}).items():
        v = theirs.get(name)
        if v is None:
            problems.append(f"parameter '{name}' = {value!r} (given by the scenario): {fmu.name} has no such variable")
        elif v.causality != "parameter" or v.variability not in ("fixed", "tunable"):
            problems.append(f"parameter '{name}' = {value!r} (given by the scenario): is {_a(v.variability)} "
                            f"{v.causality}, which cannot be set")
    return problems
