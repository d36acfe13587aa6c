"""The effects catalogue: physical effects a model of the car may lack, each a real extension of a unit switched on
by its parameters (docs/effects.md).

A scenario adds an effect in one line, by the effect's own parameters (units allowed, as everywhere)::

    [effects]
    carbody_bending = { frequency = "9.5 Hz", damping = 0.03 }

``apply_effects`` turns that into the units' start values (``carbody."bending.frequency"`` ...) when the scenario is
loaded, so every command that runs the car (simulate, compare, the GA, SSP export) runs it with the effect. The
diagnosis (diagnose.py) fits each effect's ``fitted`` parameters to a measurement, within their ``low``..``high``.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
from dataclasses import dataclass, field
from typing import Any, Callable

__all__ = ["Parameter", "Effect", "CATALOGUE", "effect", "apply_effects", "with_effects", "unit_values",
           "model_value", "present_values", "EffectError", "TRACK_KEYS", "track_switch", "track_value",
           "SECONDARY_DAMPER_LAWS"]


class EffectError(ValueError):
    """An effect named in a scenario is unknown or given wrong values."""


@dataclass(frozen=True)
class Parameter:
    name: str
    unit: str            # SI, as the units write it
    low: float           # the range the diagnosis fits within (and a scenario may give)
    high: float
    guess: float         # where a fit starts when neither the signature nor the model suggests better
    description: str
    log: bool = True     # fitted on a log scale (a stiffness, an amplitude) or a linear one
    integer: bool = False


@dataclass(frozen=True)
class Effect:
    name: str
    title: str
    unit: str                        # the unit it extends
    description: str                 # the physics, in a sentence or two
    signature: str                   # what it leaves in the residual (docs/effects.md, domain notes section 6)
    parameters: tuple[Parameter, ...]
    fitted: tuple[str, ...]          # the parameters a diagnosis fits; the others keep their given values
    to_units: Callable[[dict, dict], dict] = field(repr=False)     # (values, base tables) -> {table: {var: value}}
    from_units: Callable[[dict], dict | None] = field(repr=False)  # base tables -> the values in the model, or None

    def parameter(self, name: str) -> Parameter:
        return next(p for p in self.parameters if p.name == name)

    def defaults(self) -> dict:
        return {p.name: p.guess for p in self.parameters}


def model_value(tables: dict, table: str, name: str, unit: str) -> Any:
    """The value the model holds: the scenario's table, else the unit's start value."""
    from railcosim.fmi.build import default_start_values, read_unit

    value = (tables.get(table) or {}).get(name)
    if value is None:
        value = default_start_values(unit).get(name, read_unit(unit).variable(name).start)
    if isinstance(value, str):
        if value in ("true", "false"):
            return value == "true"
        try:
            return float(value)
        except ValueError:
            from railcosim.common.quantities import to_si

            return to_si(value, read_unit(unit).variable(name).unit or "1")
    return value


def _mode_units(mode: str):
    """to_units of a carbody flexible mode *mode* ("bending", "torsion"): its frequency, damping and length."""
    def to_units(v: dict, tables: dict) -> dict:
        out = {f"{mode}.frequency": v["frequency"], f"{mode}.damping": v["damping"]}
        if "length" in v:
            out[f"{mode}.length"] = v["length"]
        return {"carbody": out}
    return to_units


def _mode_present(mode: str):
    """from_units of a carbody flexible mode: None where its frequency is 0 (the body rigid in it)."""
    def present(tables: dict) -> dict | None:
        f = float(model_value(tables, "carbody", f"{mode}.frequency", "Carbody"))
        if f <= 0:
            return None
        return {"frequency": f, "damping": float(model_value(tables, "carbody", f"{mode}.damping", "Carbody")),
                "length": float(model_value(tables, "carbody", f"{mode}.length", "Carbody"))}
    return present


def _flow_units(v: dict, tables: dict) -> dict:
    return {"air_spring": {"pipeFlow": True, "pipeLength": v["pipe_length"], "pipeDiameter": v["pipe_diameter"]}}


def _flow_present(tables: dict) -> dict | None:
    if not model_value(tables, "air_spring", "pipeFlow", "AirSpring"):
        return None
    return {"pipe_length": float(model_value(tables, "air_spring", "pipeLength", "AirSpring")),
            "pipe_diameter": float(model_value(tables, "air_spring", "pipeDiameter", "AirSpring"))}


# the Bogie's two laws of Table 3 (a1, knee, a2, b2, a3, b3 each): its secondary vertical dampers' and its lateral ones'
SECONDARY_DAMPER_LAWS = ("verticalDamper", "lateralDamper")


def _blowoff_units(v: dict, tables: dict) -> dict:
    """Blow-off in both kinds of secondary damper, at one knee and ratio, each law keeping its own rate a1."""
    out = {}
    for law in SECONDARY_DAMPER_LAWS:
        a1 = float(model_value(tables, "bogie", f"{law}.a1", "Bogie"))
        knee, a2 = v["knee_velocity"], v["ratio"] * a1
        b2 = (a1 - a2) * knee  # continuous at the knee: a1 knee = a2 knee + b2
        out.update({f"{law}.knee": knee, f"{law}.a2": a2, f"{law}.b2": b2, f"{law}.a3": a2, f"{law}.b3": -b2})
    return {"bogie": out}


def _blowoff_present(tables: dict) -> dict | None:
    """The knee and ratio of the vertical dampers' law, else of the lateral ones', when it is not linear."""
    for law in SECONDARY_DAMPER_LAWS:
        get = {n: float(model_value(tables, "bogie", f"{law}.{n}", "Bogie")) for n in ("a1", "knee", "a2", "b2")}
        if abs(get["a2"] - get["a1"]) > 1e-9 * get["a1"] or abs(get["b2"]) > 1e-9 * get["a1"]:
            return {"knee_velocity": get["knee"], "ratio": get["a2"] / get["a1"]}
    return None


def _roundness_units(v: dict, tables: dict) -> dict:
    out = {"outOfRound.order": int(round(v["order"])), "outOfRound.amplitude": v["amplitude"]}
    for side in (1, 2):
        if f"phase_{side}" in v:
            out[f"outOfRound.phase[{side}]"] = v[f"phase_{side}"]
    return {"track_contact": out}


def _roundness_present(tables: dict) -> dict | None:
    a = float(model_value(tables, "track_contact", "outOfRound.amplitude", "TrackContact"))
    if a <= 0:
        return None
    return {"order": int(model_value(tables, "track_contact", "outOfRound.order", "TrackContact")), "amplitude": a,
            "phase_1": float(model_value(tables, "track_contact", "outOfRound.phase[1]", "TrackContact")),
            "phase_2": float(model_value(tables, "track_contact", "outOfRound.phase[2]", "TrackContact"))}


FLAT_STEPS = 4
"""The TrackContact integrator steps a flat must span as it passes the contact (the unit refuses fewer:
fmus/TrackContact/track_contact.c); vehicle/car.py shortens the unit's step to that at the run's speed."""


def _flat_units(v: dict, tables: dict) -> dict:
    return {"track_contact": {"flat.wheel": int(round(v.get("wheel", 1))), "flat.length": v["length"],
                              "flat.depth": v.get("depth", 0.0)}}


def _flat_present(tables: dict) -> dict | None:
    wheel = int(model_value(tables, "track_contact", "flat.wheel", "TrackContact"))
    if wheel <= 0:
        return None
    return {"wheel": wheel, "length": float(model_value(tables, "track_contact", "flat.length", "TrackContact")),
            "depth": float(model_value(tables, "track_contact", "flat.depth", "TrackContact"))}


def _buffer_units(v: dict, tables: dict) -> dict:
    stop = float(model_value(tables, "bogie", "buffer.stop", "Bogie"))
    return {"bogie": {"buffer.gap": v["gap"], "buffer.forceFactor": v["force_factor"],
                      "buffer.stop": max(stop, v["gap"] + 0.01)}}


def _buffer_present(tables: dict) -> dict | None:
    return {"gap": float(model_value(tables, "bogie", "buffer.gap", "Bogie")),
            "force_factor": float(model_value(tables, "bogie", "buffer.forceFactor", "Bogie"))}


def _friction_units(v: dict, tables: dict) -> dict:
    return {"bogie": {"friction.force": v["force"], "friction.stiffness": v["stiffness"]}}


def _friction_present(tables: dict) -> dict | None:
    f = float(model_value(tables, "bogie", "friction.force", "Bogie"))
    if f <= 0:
        return None
    return {"force": f, "stiffness": float(model_value(tables, "bogie", "friction.stiffness", "Bogie"))}


# The effects that live in the track's irregularities (vehicle/track.py): each parameter is a key of the scenario's
# [track] table (SI, the unit in the key's name), which the track's construction reads (vehicle/simulate.py). The
# first key of each switches it on: a value above 0.
TRACK_KEYS = {
    "rail_joints": {"depth": "joint_depth_m", "length": "joint_length_m", "spacing": "joint_spacing_m",
                    "right_offset": "joint_right_offset_m"},
    "rail_corrugation": {"amplitude": "corrugation_amplitude_m", "wavelength": "corrugation_wavelength_m",
                         "start": "corrugation_start_m", "length": "corrugation_length_m"},
}


def track_switch(name: str) -> str:
    """The parameter that switches track effect *name* on (the first of TRACK_KEYS[name])."""
    return next(iter(TRACK_KEYS[name]))


def track_value(tables: dict, name: str, parameter: str) -> float:
    """Parameter *parameter* of track effect *name* as the model with *tables* holds it: its [track] key, else the
    parameter's guess (0 for the parameter that switches the effect on)."""
    value = (tables.get("track") or {}).get(TRACK_KEYS[name][parameter])
    if value is not None:
        return float(value)
    return 0.0 if parameter == track_switch(name) else effect(name).parameter(parameter).guess


def _track_units(name: str) -> Callable[[dict, dict], dict]:
    def to_units(v: dict, tables: dict) -> dict:
        return {"track": {key: float(v[p]) for p, key in TRACK_KEYS[name].items() if p in v}}

    return to_units


def _track_present(name: str) -> Callable[[dict], dict | None]:
    def present(tables: dict) -> dict | None:
        if track_value(tables, name, track_switch(name)) <= 0:
            return None
        return {p: track_value(tables, name, p) for p in TRACK_KEYS[name]}

    return present


CATALOGUE: dict[str, Effect] = {e.name: e for e in (
    Effect("carbody_bending", "carbody first vertical bending mode", "Carbody",
           "The body shell bends as a free-free beam: a mode near 8-14 Hz excited through the pivots, with the "
           "centre and the ends moving in anti-phase.",
           "an extra peak at a fixed frequency (the same at every speed), strongest at mid-floor",
           (Parameter("frequency", "Hz", 5.0, 25.0, 10.0, "natural frequency of the mode", log=False),
            Parameter("damping", "1", 0.005, 0.2, 0.03, "its damping ratio"),
            Parameter("length", "m", 10.0, 40.0, 25.0, "length of the body shell (the mode's shape)", log=False)),
           ("frequency", "damping"), _mode_units("bending"), _mode_present("bending")),
    Effect("carbody_torsion", "carbody first torsional mode", "Carbody",
           "The body shell twists about its long axis as a free-free torsion bar: a mode near 6-20 Hz excited by the "
           "roll moments at the pivots, the two ends turning against each other about a still middle.",
           "an extra peak at a fixed frequency (the same at every speed) in the roll of the floor, the left-right "
           "difference and the lateral floor motion, stronger at the car's ends than at mid-car",
           (Parameter("frequency", "Hz", 6.0, 20.0, 10.0, "natural frequency of the mode", log=False),
            Parameter("damping", "1", 0.005, 0.2, 0.03, "its damping ratio"),
            Parameter("length", "m", 10.0, 40.0, 25.0, "length of the body shell (the mode's shape)", log=False)),
           ("frequency", "damping"), _mode_units("torsion"), _mode_present("torsion")),
    Effect("air_spring_flow", "air spring reservoir and pipe dynamics", "AirSpring",
           "Air flows through the pipe between bag and reservoir: the air column's mass and the pipe loss give a "
           "stiffness and damping that change with frequency, where a plain spring has one static stiffness.",
           "bounce and pitch peaks shifted and damped wrongly below about 3 Hz, the stiffening above them",
           (Parameter("pipe_length", "m", 0.4, 8.0, 2.0, "length of the pipe to the reservoir"),
            Parameter("pipe_diameter", "m", 0.015, 0.09, 0.04, "inner diameter of the pipe")),
           ("pipe_length", "pipe_diameter"), _flow_units, _flow_present),
    Effect("damper_blowoff", "secondary damper blow-off (bilinear)", "Bogie",
           "The secondary dampers' blow-off valves open above a knee velocity, after which the force grows at a "
           "fraction of the low-speed rate: the vertical and the lateral dampers alike, each from its own rate.",
           "an error that grows with the amplitude (worse on rough track, at speed), where the damper moves fast",
           (Parameter("knee_velocity", "m/s", 0.01, 0.3, 0.05, "relative velocity at which the valves open"),
            Parameter("ratio", "1", 0.05, 1.0, 0.3, "damping rate above the knee over the rate below it")),
           ("knee_velocity", "ratio"), _blowoff_units, _blowoff_present),
    Effect("wheel_out_of_roundness", "wheel out-of-roundness", "TrackContact",
           "Polygonal (or eccentric) wheels: the radius varies with the wheel's turn, a periodic excitation at the "
           "harmonics of the wheel rotation.",
           "narrow peaks at n v/(pi D) that move with speed, strongest on the axle box",
           (Parameter("order", "1", 1, 20, 1, "harmonic order (1 eccentric, n an n-sided polygon)", log=False,
                      integer=True),
            Parameter("amplitude", "m", 5e-6, 2e-3, 1e-4, "amplitude of the radius variation"),
            Parameter("phase_1", "rad", -math.pi, math.pi, 0.0, "phase of the left wheel", log=False),
            # the spectra see only the right wheel's phase against the left one's (in phase: bounce; against:
            # roll), so that one is fitted, from a start that has both
            Parameter("phase_2", "rad", -math.pi, math.pi, math.pi / 2, "phase of the right wheel", log=False)),
           ("order", "amplitude", "phase_2"), _roundness_units, _roundness_present),
    Effect("wheel_flat", "wheel flat", "TrackContact",
           "A flat on one wheel (worn round, as after a slide): its radius falls short over a length of the "
           "circumference, so the wheel drops and strikes the rail once per turn.",
           "impulses once per wheel revolution: all the harmonics of the rotation frequency v/(pi D) (broadband, "
           "moving with speed), and a high kurtosis on the axle box vertical",
           (Parameter("length", "m", 0.01, 0.1, 0.04, "length of the flat along the circumference"),
            Parameter("depth", "m", 0.0, 0.003, 0.0, "its depth; 0: length^2/(16 R), the depth of a rounded flat of "
                                                     "that length", log=False),
            Parameter("wheel", "1", 1, 8, 1, "the wheel: 2 (axle - 1) + 1 an axle's left, + 2 its right; axle 1 "
                                             "leads", log=False, integer=True)),
           ("length",), _flat_units, _flat_present),
    Effect("lateral_buffer", "lateral buffer contact", "Bogie",
           "The carbody meets the lateral buffers on the bogie once the lateral play (the gap) is used up.",
           "lateral only: a spiky residual with a high kurtosis, when the relative displacement exceeds the gap",
           (Parameter("gap", "m", 0.001, 0.03, 0.01, "free lateral play before the buffer"),
            Parameter("force_factor", "1", 0.1, 20.0, 1.0, "buffer force over that of eq. (10)")),
           ("gap", "force_factor"), _buffer_units, _buffer_present),
    Effect("suspension_friction", "friction in the secondary suspension", "Bogie",
           "Dry friction beside the secondary vertical dampers (guides, seals, bearings): it sticks at small motion, "
           "stiffening the suspension, and slides at its friction force.",
           "worse at small amplitude (the stick stiffens), a sign(v) term and broadband harmonics",
           (Parameter("force", "N", 100.0, 20000.0, 1500.0, "sliding force of each element"),
            Parameter("stiffness", "N/m", 1e5, 2e7, 2e6, "stiffness while it sticks")),
           ("force", "stiffness"), _friction_units, _friction_present),
    Effect("rail_joints", "dipped rail joints", "Track",
           "Jointed rail: on each rail a joint every rail length, each a versine dip of the rail head that the "
           "wheelsets run through one after the other.",
           "a comb of peaks at the harmonics of v/spacing that moves with speed, and impulsive vertical axle-box "
           "signals (a high kurtosis)",
           (Parameter("depth", "m", 2e-4, 5e-3, 1e-3, "depth of each dip at the joint"),
            Parameter("length", "m", 0.3, 3.0, 1.0, "length of each dip along the rail"),
            Parameter("spacing", "m", 10.0, 60.0, 25.0, "distance between joints (the rail length)", log=False),
            Parameter("right_offset", "m", 0.0, 60.0, 0.0, "the right rail's joints after the left rail's (0: "
                      "square joints, half the spacing: staggered)", log=False)),
           ("depth", "length"), _track_units("rail_joints"), _track_present("rail_joints")),
    Effect("rail_corrugation", "rail corrugation", "Track",
           "Periodic wear of the rail heads: worn troughs at one wavelength between crests at the rail's height, on "
           "both rails alike, on all the track or a stretch of it.",
           "a narrow peak at v/wavelength that moves with speed, strongest on the axle box, at no harmonic of the "
           "wheel's rotation",
           (Parameter("amplitude", "m", 5e-6, 5e-4, 5e-5, "half the peak-to-trough depth of the wave"),
            Parameter("wavelength", "m", 0.03, 2.0, 0.5, "wavelength along the rail"),
            Parameter("start", "m", 0.0, 1e5, 0.0, "where the corrugated stretch begins along the track",
                      log=False),
            Parameter("length", "m", 0.0, 1e6, 0.0, "length of the corrugated stretch (0: to the track's end)",
                      log=False)),
           ("amplitude", "wavelength"), _track_units("rail_corrugation"), _track_present("rail_corrugation")),
)}


def effect(name: str) -> Effect:
    if name not in CATALOGUE:
        close = difflib.get_close_matches(name, list(CATALOGUE), n=1)
        hint = f"did you mean '{close[0]}'?" if close else "the catalogue holds " + ", ".join(CATALOGUE)
        raise EffectError(f"no effect '{name}'; {hint}")
    return CATALOGUE[name]


def unit_values(name: str, values: dict, tables: dict) -> dict:
    """The units' start values, by scenario table, that put effect *name* with *values* into a model whose tables are
    *tables* (the values not given keep the model's, or the parameter's guess)."""
    e = effect(name)
    full = {**{p.name: p.guess for p in e.parameters if p.name in e.fitted}, **(e.from_units(tables) or {}), **values}
    return e.to_units(full, tables)


def present_values(name: str, tables: dict) -> dict | None:
    """The values of effect *name* the model with *tables* already holds, or None when the model lacks it."""
    return effect(name).from_units(tables)


def _checked(scenario, name: str, given: Any) -> dict:
    where = f"effects.{name}"
    try:
        e = effect(name)
    except EffectError as err:
        raise scenario.error(where, str(err)) from None
    if not isinstance(given, dict):
        raise scenario.error(where, f"expected a table of {e.title}'s parameters: "
                                    + ", ".join(f"{p.name} ({p.unit})" for p in e.parameters))
    values = {}
    for key, value in given.items():
        names = [p.name for p in e.parameters]
        if key not in names:
            close = difflib.get_close_matches(key, names, n=1)
            hint = f"did you mean '{close[0]}'?" if close else "its parameters are " + ", ".join(names)
            raise scenario.error(where, f"{name} has no parameter '{key}'; {hint}")
        p = e.parameter(key)
        if isinstance(value, str):
            from railcosim.common.quantities import QuantityError, to_si

            try:
                value = to_si(value, p.unit)
            except QuantityError as err:
                raise scenario.error(where, f"{key} is in {p.unit}: {err}") from None
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise scenario.error(where, f"expected a number ({p.unit}), got {value!r}")
        if p.integer and value != int(value):
            raise scenario.error(where, f"{key} is a whole number, got {value!r}")
        if not p.low <= value <= p.high:
            raise scenario.error(where, f"{key} = {value:g} {p.unit} is outside the range "
                                                   f"[{p.low:g}, {p.high:g}] {p.unit} this effect takes")
        values[key] = int(value) if p.integer else float(value)
    return values


def apply_effects(scenario) -> None:
    """Merge the scenario's ``[effects]`` into its units' tables (called when a scenario is loaded). A unit value the
    scenario sets itself and an effect sets differently is an error: one of the two would be ignored."""
    for name, given in dict(scenario.get("effects") or {}).items():
        values = _checked(scenario, name, given)
        for table, entries in unit_values(name, values, scenario.data).items():
            target = scenario.data.setdefault(table, {})
            for var, value in entries.items():
                own = target.get(var)
                # the same file setting both is a contradiction; a base it extends is overridden by the effect
                if own is not None and _origin_file(scenario, f"{table}.{var}") == \
                        _origin_file(scenario, f"effects.{name}") and not _same(own, value):
                    where = scenario.where(f"{table}.{var}")
                    raise scenario.error(f"effects.{name}", f"sets {table}.\"{var}\" = {value!r}, which the "
                                                            f"scenario sets to {own!r} at {where}")
                target[var] = value
                scenario.origins.setdefault(f"{table}.{var}", scenario.origins.get(f"effects.{name}", "--set"))


def _origin_file(scenario, dotted: str):
    origin = scenario.origins.get(dotted)
    return origin if isinstance(origin, str) or origin is None else str(origin[0])


def _same(a: Any, b: Any) -> bool:
    try:
        return math.isclose(float(a), float(b), rel_tol=1e-12)
    except (TypeError, ValueError):
        return a == b


def with_effects(scenario, effects: dict[str, dict], without: bool = False):
    """A copy of *scenario* with *effects* ({name: values}) added to its model (values not given keep the model's);
    with *without*, the effects the scenario itself names are taken out first (the model before they were added)."""
    source = scenario.base_data if without and scenario.base_data is not None else scenario.data
    data = copy.deepcopy(source)
    origins = dict(scenario.origins)
    if without:
        data.pop("effects", None)
    for name, values in effects.items():
        for table, entries in unit_values(name, values, data).items():
            data.setdefault(table, {}).update(entries)
    return dataclasses.replace(scenario, data=data, origins=origins, base_data=None)


def effects_markdown() -> str:
    """The catalogue as Markdown tables (docs/effects.md holds this text; tests/test_effects.py checks it)."""
    out = []
    for e in CATALOGUE.values():
        out.append(f"### `{e.name}`: {e.title}\n\n{e.description} Unit: {e.unit}. Signature: {e.signature}.\n")
        out.append("| parameter | unit | range | fitted | what it is |\n|---|---|---|---|---|")
        for p in e.parameters:
            out.append(f"| `{p.name}` | {p.unit} | {p.low:g} .. {p.high:g} | {'yes' if p.name in e.fitted else 'no'} "
                       f"| {p.description} |")
        out.append("")
    return "\n".join(out)
