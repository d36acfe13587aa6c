"""The car as an SSP 1.0 package (System Structure and Parameterization): written from a scenario, and run directly.

``export_ssp(scenario, out)`` writes ``SystemStructure.ssd`` (every unit instance as a component with its
connectors, SI units and parameter bindings; every connection; the units' definitions; the run's settings, in the
DefaultExperiment) and, under ``resources/``, each FMU once. It is validated against the SSP 1.0 schemas that fmpy
ships before it is written.

``read_ssp(path)`` reads a package, ours or another tool's (through fmpy's reader, which validates it), into the
master's system. A package of another tool holds FMU components only; it runs with the master's defaults (1 ms
macro step, Gauss-Seidel in document order) up to its DefaultExperiment's stop time.

The car is FMUs only: the track is the Track unit (``vehicle/track_unit.py``), which carries the irregularities in
its own resources and whose parameters place the wheelsets on it, so another SSP engine runs the whole car
(docs/integration.md). Packages written before it, with a track component of type ``application/x-railcosim-track``
and ``resources/track.csv``, are still read.
"""

from __future__ import annotations

import logging
import copy
import dataclasses
import re
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from railcosim.cosim.master import Component, Connection, Source, System
from railcosim.common.quantities import base_exponents

__all__ = ["export_ssp", "read_ssp", "run_ssp", "SspError", "SspCar", "validate_ssd"]

log = logging.getLogger(__name__)

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
FMU_TYPE = "application/x-fmu-sharedlibrary"
TRACK_TYPE = "application/x-railcosim-track"
SETTINGS_ANNOTATION = "org.railcosim.simulation"


class SspError(ValueError):
    """An SSP package that cannot be read or run: the message names the package and what is wrong."""


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _schema() -> etree.XMLSchema:
    import fmpy.ssp

    return etree.XMLSchema(file=str(Path(fmpy.ssp.__file__).parent / "schema" / "SystemStructureDescription.xsd"))


def validate_ssd(root: etree._Element) -> list[str]:
    """Problems of a SystemStructure.ssd against the SSP 1.0 schema; [] if it is valid."""
    schema = _schema()
    if schema.validate(root):
        return []
    return [f"line {e.line}: {e.message}" for e in schema.error_log]


# ---------------------------------------------------------------------------------------------------------- export

def _value_element(parent: etree._Element, prefix: str, value, unit: str | None = None) -> None:
    if isinstance(value, bool):
        etree.SubElement(parent, _q(prefix, "Boolean"), value="true" if value else "false")
    elif isinstance(value, int):
        etree.SubElement(parent, _q(prefix, "Integer"), value=str(value))
    else:
        attrs = {"value": repr(float(value))}
        if unit:
            attrs["unit"] = unit
        etree.SubElement(parent, _q(prefix, "Real"), **attrs)


def _connector(parent: etree._Element, name: str, kind: str, type_: str = "Real", unit: str | None = None) -> None:
    c = etree.SubElement(parent, _q("ssd", "Connector"), name=name, kind=kind)
    attrs = {"unit": unit} if unit and type_ == "Real" else {}
    etree.SubElement(c, _q("ssc", type_ if type_ in ("Real", "Integer", "Boolean", "String") else "Real"), **attrs)


def _parameter_binding(parent: etree._Element, name: str, values: dict, units: dict[str, str | None]) -> None:
    bindings = etree.SubElement(parent, _q("ssd", "ParameterBindings"))
    binding = etree.SubElement(bindings, _q("ssd", "ParameterBinding"))
    pv = etree.SubElement(binding, _q("ssd", "ParameterValues"))
    ps = etree.SubElement(pv, _q("ssv", "ParameterSet"), version="1.0", name=name)
    params = etree.SubElement(ps, _q("ssv", "Parameters"))
    for key, value in values.items():
        p = etree.SubElement(params, _q("ssv", "Parameter"), name=key)
        _value_element(p, "ssv", value, units.get(key))


def identifier(text: str) -> str:
    """*text* as an identifier (letters, digits, underscores; not starting with a digit), as SSP engines want the
    names of systems and packages."""
    name = re.sub(r"\W", "_", text) or "car"
    return f"_{name}" if name[0].isdigit() else name


def export_ssp(scenario, out: str | Path) -> Path:
    """Write the scenario's car as an SSP 1.0 package at *out* (whole, or not at all)."""
    from fmpy import read_model_description

    from railcosim.common.results import atomic_write
    from railcosim.vehicle.simulate import track_of
    from railcosim.vehicle.settings import settings_of
    from railcosim.vehicle.car import vehicle_system

    out = Path(out)
    s = settings_of(scenario)
    track = track_of(scenario, s.speed_kmh / 3.6 * s.duration_s + 40.0)
    # the car of FMUs only: the track is the Track unit, which carries the irregularities in its resources
    data = copy.deepcopy(scenario.data)
    data.setdefault("track", {})["as_unit"] = True
    vehicle = vehicle_system(dataclasses.replace(scenario, data=data), s.duration_s, track)
    system = vehicle.system
    uses: dict[str, dict[str, str]] = {c.name: {} for c in system.components}
    for conn in system.connections:
        (si, sv), (ti, tv) = conn.split()
        if si in uses:
            uses[si][sv] = "output"
        uses[ti][tv] = "input"

    # the name an identifier (engines use it as one), the title as the description
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap={k: v for k, v in NS.items()},
                         version="1.0", name=identifier(scenario.path.stem),
                         description=str(scenario.get("title", scenario.path.stem))[:200], generationTool="railcosim")
    car = etree.SubElement(root, _q("ssd", "System"), name="car",
                           description=f"railcosim car of {scenario.path.name}")
    elements = etree.SubElement(car, _q("ssd", "Elements"))
    resources: dict[str, bytes] = {}
    sources: dict[Path, str] = {}
    all_units: set[str] = set()
    for comp in system.components:
        fmu = Path(comp.fmu)
        if fmu not in sources:
            model = read_model_description(str(fmu)).modelName  # Track.fmu, not the build's Track-<digest>.fmu
            name = f"resources/{model}.fmu"
            k = 2
            while name in resources:
                name, k = f"resources/{model}_{k}.fmu", k + 1
            sources[fmu] = name
            resources[name] = fmu.read_bytes()
        md = {v.name: v for v in read_model_description(str(fmu)).modelVariables}
        element = etree.SubElement(elements, _q("ssd", "Component"), name=comp.name, type=FMU_TYPE,
                                   source=sources[fmu])
        connectors = etree.SubElement(element, _q("ssd", "Connectors"))
        for var, kind in uses[comp.name].items():
            v = md[var]
            _connector(connectors, var, kind, v.type, v.unit)
            all_units.add(v.unit or "")
        for key in comp.parameters:
            v = md[key]
            _connector(connectors, key, "parameter", v.type, v.unit)
            all_units.add(v.unit or "")
        _parameter_binding(element, comp.name, comp.parameters, {k: md[k].unit for k in comp.parameters})

    connections = etree.SubElement(car, _q("ssd", "Connections"))
    for conn in system.connections:
        (si, sv), (ti, tv) = conn.split()
        etree.SubElement(connections, _q("ssd", "Connection"), startElement=si, startConnector=sv, endElement=ti,
                         endConnector=tv)

    units = etree.SubElement(root, _q("ssd", "Units"))
    for unit in sorted(u for u in all_units if u):
        u = etree.SubElement(units, _q("ssc", "Unit"), name=unit)
        etree.SubElement(u, _q("ssc", "BaseUnit"), **{k: str(v) for k, v in base_exponents(unit).items()})
    experiment = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime="0.0",
                                  stopTime=repr(float(s.duration_s)))
    # the master's settings where SSP 1.0 allows an annotation and engines that do not know it pass it by
    annotations = etree.SubElement(experiment, _q("ssd", "Annotations"))
    annotation = etree.SubElement(annotations, _q("ssc", "Annotation"), type=SETTINGS_ANNOTATION)
    settings = etree.SubElement(annotation, "{urn:railcosim}Simulation", nsmap={"rc": "urn:railcosim"})
    for key, value in vars(s).items():
        settings.set(key, repr(value) if not isinstance(value, str) else value)
    settings.set("track_source", vehicle.track_source)
    settings.set("air_spring", repr(dict(scenario.get("air_spring") or {})))

    problems = validate_ssd(root)
    if problems:  # our writer's bug, not the user's: say so plainly
        raise SspError(f"the SystemStructure.ssd written for {scenario.path} does not validate against SSP 1.0:\n  "
                       + "\n  ".join(problems[:20]))
    resources["SystemStructure.ssd"] = etree.tostring(root, xml_declaration=True, encoding="UTF-8",
                                                      pretty_print=True)
    import io

    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(resources):
            zf.writestr(zipfile.ZipInfo(name, date_time=(2000, 1, 1, 0, 0, 0)), resources[name])
    atomic_write(out, buffer.getvalue())
    return out


# ------------------------------------------------------------------------------------------------------------ read

@dataclass
class SspCar:
    """What an SSP package holds, ready for the master: the system, the run's settings, the track if it has one."""

    system: System
    settings: object                   # simulate.SimulationSettings
    track: object | None               # track.TrackIrregularities, for our car
    placement: object | None           # vehicle.TrackPlacement
    track_source: str
    air_spring: dict
    folder: Path                       # the unpacked package (removed by close())
    start_s: float = 0.0               # the DefaultExperiment's startTime

    def close(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


def _outputs(components: list[Component]) -> tuple[list[str], list[str]]:
    """Every output of the components that the master records (Real, Integer, Boolean), and those it cannot."""
    from fmpy import read_model_description

    record, left = [], []
    for c in components:
        for v in read_model_description(str(c.fmu), validate=False).modelVariables:
            if v.causality == "output":
                (record if v.type in ("Real", "Integer", "Boolean") else left).append(f"{c.name}.{v.name}")
    return record, left


def _unpack(path: Path, dest: Path) -> None:
    """Unpack the package, refusing any entry that would land outside *dest*."""
    with zipfile.ZipFile(path) as zf:
        for info in zf.infolist():
            name = info.filename
            target = (dest / name).resolve()
            if name.startswith(("/", "\\")) or ".." in Path(name).parts or dest.resolve() not in target.parents:
                raise SspError(f"{path}: entry '{name}' would be written outside the package folder")
        zf.extractall(dest)


def _parameters(element) -> dict:
    out = {}
    for binding in element.parameterBindings:
        if binding.source is not None and not binding.parameterValues:
            raise SspError(f"component '{element.name}': parameter bindings from '{binding.source}' are not supported")
        for ps in binding.parameterValues:
            for p in ps.parameters:
                prefix = binding.prefix or ""
                name = p.name[len(prefix):] if prefix and p.name.startswith(prefix) else p.name
                if p.type == "Real":
                    out[name] = float(p.value)
                elif p.type == "Boolean":
                    out[name] = p.value in ("true", "1")
                elif p.type in ("Integer", "Enumeration"):
                    out[name] = int(p.value)
                else:
                    raise SspError(f"component '{element.name}': parameter '{p.name}' of type {p.type} is not "
                                   "supported")
    return out


def read_ssp(path: str | Path) -> SspCar:
    """Read an SSP 1.0 package into the master's system (validated against the schemas by fmpy's reader)."""
    from fmpy.ssp.ssd import read_ssd

    from railcosim.vehicle.settings import SimulationSettings
    from railcosim.vehicle.track import read_track_csv
    from railcosim.vehicle.car import TrackPlacement, track_signals

    path = Path(path)
    if not zipfile.is_zipfile(path):
        raise SspError(f"{path}: not an SSP package (not a zip file)")
    try:
        ssd = read_ssd(str(path), validate=True)
    except Exception as e:
        raise SspError(f"{path}: {e}") from None
    folder = Path(tempfile.mkdtemp(prefix="railcosim-ssp-"))
    try:
        _unpack(path, folder)
        root = etree.parse(str(folder / "SystemStructure.ssd")).getroot()
        nested = [e for e in ssd.system.elements if not hasattr(e, "source")]
        if nested:
            raise SspError(f"{path}: nested systems and signal dictionaries are not supported "
                           f"({', '.join(e.name for e in nested)})")
        components, sources = [], []
        track = placement = None
        for element in ssd.system.elements:
            kind = element.type or FMU_TYPE
            resource = folder / element.source
            if not resource.is_file():
                raise SspError(f"{path}: component '{element.name}': no file '{element.source}' in the package")
            if kind == FMU_TYPE:
                components.append(Component(element.name, resource, _parameters(element)))
                ours = _track_unit(resource, components[-1].parameters, folder / f".{element.name}")
                if ours is not None:  # our car's Track unit: the irregularities and the placement, for the report
                    track, placement = ours
            elif kind == TRACK_TYPE:  # the track component of the packages written before the Track unit
                p = _parameters(element)
                offsets = {k.split(".", 1)[1]: v for k, v in p.items() if k.startswith("offset.")}
                track = read_track_csv(resource, p["ds"])
                placement = TrackPlacement(speed=p["speed"], offsets=offsets, start=p["start"], ramp=p["ramp"])
                sources.append(Source(element.name, track_signals(track, placement)))
            else:
                raise SspError(f"{path}: component '{element.name}' is of type '{kind}'; FMUs "
                               f"({FMU_TYPE}) and the railcosim track are supported")
        elements = {(e.get("startElement"), e.get("startConnector"), e.get("endElement"), e.get("endConnector")): e
                    for e in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", NS)}
        units, connector_units = _declared_units(root)
        connections = []
        for c in ssd.system.connections:
            if c.startElement is None or c.endElement is None:
                raise SspError(f"{path}: connection {c.startConnector} -> {c.endConnector} goes to the system's own "
                               "connectors; only connections between components are supported")
            start, end = (c.startElement, c.startConnector), (c.endElement, c.endConnector)
            gain, offset = _transformation(elements.get((*start, *end)), start, end, units, connector_units, path)
            connections.append(Connection(".".join(start), ".".join(end), gain, offset))
        settings, track_source, air_spring = _settings(root, path)
        experiment = root.find("ssd:DefaultExperiment", NS)
        start_s = float(experiment.get("startTime", 0.0)) if experiment is not None else 0.0
        if settings is None:
            if experiment is None or experiment.get("stopTime") is None:
                raise SspError(f"{path}: no DefaultExperiment stopTime: how long to run is not known")
            duration = float(experiment.get("stopTime")) - start_s
            if not duration > 0:
                raise SspError(f"{path}: DefaultExperiment stopTime {experiment.get('stopTime')} is not after its "
                               f"startTime {start_s:g}")
            step = _components_step(components)
            settings = SimulationSettings(duration_s=duration, settle_s=0.0, comfort_window_s=duration,
                                          macro_step_s=step, output_interval_s=step)
        elif start_s != 0.0:
            raise SspError(f"{path}: the car's package runs from t = 0, its DefaultExperiment says startTime "
                           f"{start_s:g}")
        return SspCar(System(components=components, connections=connections, sources=sources), settings, track,
                      placement, track_source, air_spring, folder, start_s)
    except Exception:
        shutil.rmtree(folder, ignore_errors=True)
        raise


def _track_unit(fmu: Path, parameters: dict, scratch: Path):
    """(track, placement) if *fmu* is railcosim's Track unit, else None."""
    from fmpy import read_model_description

    from railcosim.vehicle.car import TrackPlacement
    from railcosim.vehicle.track import read_track_csv
    from railcosim.vehicle.track_unit import RESOURCE, placement_of, track_parameters

    md = read_model_description(str(fmu), validate=False)
    if md.modelName != "Track" or not (md.generationTool or "").startswith("railcosim"):
        return None
    defaults = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter" and v.start}
    placement = TrackPlacement(**placement_of({**defaults, **parameters}))
    track_parameters(placement)  # in the unit's ranges
    with zipfile.ZipFile(fmu) as zf:
        scratch.mkdir(parents=True, exist_ok=True)
        csv = scratch / RESOURCE
        csv.write_bytes(zf.read(f"resources/{RESOURCE}"))
    return read_track_csv(csv, _spacing(csv)), placement


def _spacing(csv: Path) -> float:
    """The sample spacing of a track file as the Track unit carries it (its first two distances)."""
    rows = [line for line in csv.read_text().splitlines() if line.strip() and not line.startswith("#")]
    return float(rows[2].split(",")[0]) - float(rows[1].split(",")[0])


DEFAULT_STEP_S = 1e-3  # a package of other units that states no step, and whose units state none


def _components_step(components: list[Component]) -> float:
    """The macro step for a package without the master's settings: the smallest DefaultExperiment stepSize its
    units state (SSP 1.0's DefaultExperiment has none), else DEFAULT_STEP_S."""
    from fmpy import read_model_description

    steps = []
    for c in components:
        experiment = read_model_description(str(c.fmu), validate=False).defaultExperiment
        if experiment is not None and experiment.stepSize:
            steps.append(float(experiment.stepSize))
    return min(steps) if steps else DEFAULT_STEP_S


def _declared_units(root) -> tuple[dict, dict]:
    """The SSD's units (name -> (base-unit exponents, factor, offset)) and each component connector's unit."""
    units = {}
    for unit in root.iterfind("ssd:Units/ssc:Unit", NS):
        base = unit.find("ssc:BaseUnit", NS)
        if base is None:
            continue
        exponents = tuple(int(base.get(k, 0)) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"))
        units[unit.get("name")] = (exponents, float(base.get("factor", 1.0)), float(base.get("offset", 0.0)))
    connector_units = {}
    for component in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        for connector in component.iterfind("ssd:Connectors/ssd:Connector", NS):
            real = connector.find("ssc:Real", NS)
            if real is not None and real.get("unit"):
                connector_units[(component.get("name"), connector.get("name"))] = real.get("unit")
    return units, connector_units


def _transformation(element, start: tuple, end: tuple, units: dict, connector_units: dict, path: Path):
    """(gain, offset) of a connection: its ssc:LinearTransformation (end = factor start + offset), then the
    conversion between its connectors' declared units (value in base units = factor value + offset), unless the
    connection suppresses it."""
    label = f"{'.'.join(start)} -> {'.'.join(end)}"
    gain, offset = 1.0, 0.0
    if element is None:
        return gain, offset
    for tag in ("BooleanMappingTransformation", "IntegerMappingTransformation", "EnumerationMappingTransformation"):
        if element.find(f"ssc:{tag}", NS) is not None or element.find(f"ssd:{tag}", NS) is not None:
            raise SspError(f"{path}: connection {label} has an ssc:{tag}, which is not supported (only "
                           "ssc:LinearTransformation is)")
    linear = element.find("ssc:LinearTransformation", NS)
    if linear is None:
        linear = element.find("ssd:LinearTransformation", NS)  # as some tools write it
    if linear is not None:
        gain, offset = float(linear.get("factor", 1.0)), float(linear.get("offset", 0.0))
    if element.get("suppressUnitConversion") in ("true", "1"):
        return gain, offset
    a_name, b_name = connector_units.get(start), connector_units.get(end)
    if a_name and b_name and a_name != b_name:
        missing = [n for n in (a_name, b_name) if n not in units]
        if missing:
            raise SspError(f"{path}: connection {label} joins units {a_name} and {b_name}, but {missing[0]} has no "
                           "ssc:BaseUnit in the package's ssd:Units: the conversion is not known")
        a, b = units[a_name], units[b_name]
        if a[0] != b[0]:
            raise SspError(f"{path}: connection {label} joins {a_name} and {b_name}, which measure different "
                           "quantities")
        gain, offset = gain * a[1] / b[1], (offset * a[1] + a[2] - b[2]) / b[1]
    return gain, offset


def _settings(root, path: Path):
    import ast

    from railcosim.vehicle.settings import SimulationSettings

    for a in [*root.findall("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation", NS),
              *root.findall("ssd:Annotations/ssc:Annotation", NS)]:  # where this writes it, and where it did
        if a.get("type") != SETTINGS_ANNOTATION:
            continue
        e = a.find("{urn:railcosim}Simulation")
        if e is None:
            raise SspError(f"{path}: annotation {SETTINGS_ANNOTATION} has no Simulation element")
        fields = SimulationSettings.__dataclass_fields__
        values = {}
        for key, text in e.attrib.items():
            if key in fields:
                values[key] = text if fields[key].type in ("str", str) else ast.literal_eval(text)
        return (SimulationSettings(**values), e.get("track_source", ""),
                ast.literal_eval(e.get("air_spring", "{}")))
    return None, "", {}


# ------------------------------------------------------------------------------------------------------------- run

def run_ssp(path: str | Path, out_dir: str | Path, show_progress: bool = True, step_s: float | None = None,
            command_started: float | None = None) -> dict:
    """Run an SSP package and write its results. Our car (the track and the sensors' instances present) gets the
    full ride-comfort evaluation of ``simulate.run_scenario``; any other system every output of its components
    (Real, Integer, Boolean) as a time series (``timeseries.csv``) and ``summary.json`` with their final values,
    from the DefaultExperiment's startTime to its stopTime. *step_s* overrides the package's macro step (and the
    output interval of another tool's package)."""
    import time

    from railcosim.cosim.master import Master
    from railcosim.common.results import ResultFolder, recover, write_json, write_text
    from railcosim.vehicle.simulate import run_vehicle, timeseries_csv
    from railcosim.vehicle.car import SENSORS, Vehicle, car_record

    started = time.perf_counter()
    path, out_dir = Path(path), Path(out_dir)
    car = read_ssp(path)
    try:
        names = {c.name for c in car.system.components}
        root = etree.parse(str(car.folder / "SystemStructure.ssd")).getroot()
        title = root.get("description") or root.get("name", path.stem)  # ours: the scenario's title
        s = car.settings
        if step_s is not None:
            from dataclasses import replace

            every = s.output_interval_s / s.macro_step_s
            s = replace(s, macro_step_s=step_s, output_interval_s=step_s * (every if car.track is not None else 1))
        if car.track is not None and {ref.split(".")[0] for ref, _ in SENSORS.values()} <= names:
            offsets = [car.placement.offsets[k] for k in sorted(car.placement.offsets)]
            vehicle = Vehicle(system=car.system, record=car_record(), speed=car.placement.speed, offsets=offsets,
                              track_source=car.track_source, track=car.track, placement=car.placement)
            about = {"scenario": str(path), "title": title, "air_spring": car.air_spring}
            return run_vehicle(vehicle, s, about, out_dir, show_progress, started=started,
                               command_started=command_started)
        for note in recover(out_dir):
            log.info(note)
        outputs, unrecorded = _outputs(car.system.components)
        master = Master(car.system, s.macro_step_s, order=s.order, extrapolation=s.extrapolation, record=outputs,
                        output_interval=s.output_interval_s)
        result = master.run(car.start_s + s.duration_s, start_time=car.start_s)
        summary = {"ssp": str(path), "title": title, "start_s": car.start_s, "simulated_s": float(result.time[-1]),
                   "macro_step_s": s.macro_step_s, "final": {k: float(v[-1]) for k, v in result.values.items()},
                   "wall_s": time.perf_counter() - started, "files": ["timeseries.csv"]}
        if result.stopped:
            summary["stopped"] = result.stopped
        if unrecorded:
            summary["not_recorded"] = unrecorded
        with ResultFolder(out_dir, quiet=True) as folder:  # in place of the folder's previous result when complete
            write_text(folder / "timeseries.csv", timeseries_csv({"time_s": result.time, **result.values},
                                                                  {"time_s": "s", **result.units}))
            write_json(folder / "summary.json", summary)
        return summary
    finally:
        car.close()
