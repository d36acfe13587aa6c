"""A unit's interface as Markdown, from its modelDescription (the one source of truth): docs/units.md."""

from __future__ import annotations

from railcosim.fmi.build import default_resources, read_unit, reads_resources, unit_names

__all__ = ["unit_markdown", "units_markdown"]

SECTIONS = (("input", "Inputs"), ("output", "Outputs"), ("parameter", "Parameters"),
            ("calculatedParameter", "Calculated parameters"), ("local", "Derivatives and locals"))


# a small drive of each unit from another tool (fmpy here), about its static load (what the rest of the car would
# carry: docs/vehicle.md): inputs moved, one output read; the tests run each as docs/units.md prints it. A moved
# position goes in with its velocity (the units' dampers and creep forces read the rate port, not the position's
# slope), as the car's connections give both.
EXAMPLES = {
    "AirSpring": ({"r_rel[3]": "-0.004 * np.sin(2 * np.pi * 2.0 * t)",
                   "v_rel[3]": "-0.004 * 2 * np.pi * 2.0 * np.cos(2 * np.pi * 2.0 * t)"}, "f[3]",
                  "4 mm vertical at 2 Hz: the force about the static 81 kN"),
    "Bogie": ({"airSpring[1].f[3]": "81269.0 + 0 * t", "airSpring[2].f[3]": "81269.0 + 0 * t",
               "wheelset[1].r[3]": "0.002 * np.sin(2 * np.pi * 5.0 * t)",
               "wheelset[1].v[3]": "0.002 * 2 * np.pi * 5.0 * np.cos(2 * np.pi * 5.0 * t)"}, "wheelset[1].f[3]",
              "the carbody's load on the air springs, the leading axle box moved 2 mm at 5 Hz: the primary force"),
    "Carbody": ({"front.f[3]": "162561.0 + 2000.0 * np.sin(2 * np.pi * 1.0 * t)", "rear.f[3]": "162561.0 + 0 * t"},
                "sensor[1].a[3]", "carried at both pivots, 2 kN more at 1 Hz at the front: the floor's acceleration"),
    "TrackContact": ({"primary.f[3]": "-95217.0 + 0 * t", "track.vertical": "0.001 * np.sin(2 * np.pi * 10.0 * t)",
                      "track.verticalRate": "0.001 * 2 * np.pi * 10.0 * np.cos(2 * np.pi * 10.0 * t)"},
                     "wheel[1].Q", "the axle load, a 1 mm vertical irregularity at 10 Hz: the left wheel's force"),
    "Track": ({}, "wheelset[1].vertical", "no inputs: the default track (the flagship's first 120 m) fading in under "
              "the leading wheelset at 80 km/h"),
}


def example(name: str) -> str:
    """Python that drives the built unit with fmpy (``railcosim build NAME --out .`` first), as another tool would."""
    inputs, output, what = EXAMPLES[name]
    columns = ", ".join(inputs.values())
    dtype = ", ".join(f'("{port}", float)' for port in inputs)
    lines = [f"# {what} (railcosim build {name} --out . writes {name}.fmu)", "import numpy as np; from fmpy import "
             "simulate_fmu"]
    if inputs:
        lines += ["t = np.linspace(0.0, 1.0, 1001)",
                  f'u = np.array(list(zip(t, {columns})), dtype=[("time", float), {dtype}])']
    given = ", input=u" if inputs else ""
    return "\n".join(lines + [
        f'r = simulate_fmu("{name}.fmu", stop_time=1.0, output_interval=1e-3{given}, output=["{output}"])',
        f'print(r["{output}"].min(), r["{output}"].max())'])


def unit_markdown(name: str) -> str:
    desc = read_unit(name)
    root = desc.tree.getroot()
    lines = [f"## {desc.name}", "", root.get("description", ""), ""]
    states = [desc.variables[v.derivative_of - 1] for v in desc.variables if v.derivative_of is not None]
    if states:
        summary = (f"{len(states)} states, integrated with RK4 inside `fmi2DoStep` at `integrator.stepSize` (the FMU "
                   "state, `fmi2GetFMUstate` / `fmi2SerializeFMUstate`, holds them with the inputs and their slopes, "
                   "as plain data): " + ", ".join(f"`{s.name}` ({s.unit or '1'})" for s in states) + ".")
    else:
        summary = ("None: the outputs are functions of time, the parameters and the inputs, which `fmi2DoStep` "
                   "evaluates at the step's end (the FMU state holds the time and the values, as plain data).")
    lines += ["### Internal states", "", summary, ""]
    if reads_resources(name):
        files = ", ".join(f"`resources/{f}`" for f in default_resources(name))
        lines += ["### Resources", "",
                  f"Reads {files} of its FMU at `fmi2Instantiate` (a missing or malformed file fails it with the file "
                  f"and the line); `railcosim build {name}` ships the defaults of `fmus/{name}/resources/`.", ""]
    lines += ["### From another tool", "", "```python", example(name), "```", ""]
    for causality, title in SECTIONS:
        vs = [v for v in desc.variables if v.causality == causality]
        if not vs:
            continue
        lines += [f"### {title}", "", "| name | vr | type | unit | start | description |", "|---|---|---|---|---|---|"]
        for v in vs:
            start = v.start if v.start is not None else ""
            if v.min is not None or v.max is not None:  # the physical range a scenario is held to
                start = f"{start} (range {v.min if v.min is not None else '-inf':g} .. " \
                        f"{v.max if v.max is not None else 'inf':g})"
            lines.append(f"| `{v.name}` | {v.value_reference} | {v.type} | {v.unit or ''} | {start} | "
                         f"{v.description.replace('|', '/')} |")
        lines.append("")
    return "\n".join(lines)


def units_markdown() -> str:
    head = ("# Units\n\nGenerated from `modelDescription/*.xml` by `railcosim describe > docs/units.md`; "
            "a test keeps it current. Value references (vr) are unique per type. The start values are the XML's (the "
            "paper's values as printed); `railcosim build` gives a unit the values of its default scenario "
            "(AirSpring: `scenarios/airspring-normal.toml`), `railcosim build --as-printed` these.\n")
    return head + "\n" + "\n".join(unit_markdown(n) for n in unit_names())
