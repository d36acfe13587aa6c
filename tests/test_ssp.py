"""SSP 1.0 packages: the flagship car round-trips through one to the same result; a package written by hand, as
another tool would write it, runs; a package that would unpack outside its folder is refused."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from lxml import etree

from railcosim.common.paths import scenarios_dir
from railcosim.scenario.files import load_scenario
from railcosim.vehicle.simulate import run_scenario
from railcosim.vehicle.ssp import SspError, export_ssp, read_ssp, run_ssp, validate_ssd
from railcosim.vehicle.simulate import read_timeseries

SHORT = ["simulation.duration_s=7.0", "simulation.settle_s=2.0"]


def test_the_flagship_round_trips_through_ssp_to_the_same_result(tmp_path):
    scenario = load_scenario(scenarios_dir() / "straight-80kmh.toml", SHORT)
    package = export_ssp(scenario, tmp_path / "car.ssp")
    with zipfile.ZipFile(package) as zf:
        names = set(zf.namelist())
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    assert names == {"SystemStructure.ssd", "resources/AirSpring.fmu", "resources/Bogie.fmu", "resources/Carbody.fmu",
                     "resources/TrackContact.fmu", "resources/Track.fmu"}  # FMUs only: the track is a unit
    assert validate_ssd(root) == []
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}
    components = root.findall(".//ssd:Component", ns)
    assert len(components) == 12 and {c.get("type") for c in components} == {"application/x-fmu-sharedlibrary"}
    assert root.get("name") == "straight_80kmh" and root.get("name").isidentifier()  # engines take it as a name
    assert root.find("ssd:Annotations", ns) is None  # the master's settings sit in the DefaultExperiment
    assert root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation", ns).get("type") == \
        "org.railcosim.simulation"
    f3 = root.find(".//ssd:Component[@name='airSpring11']/ssd:Connectors/ssd:Connector[@name='f[3]']", ns)
    assert f3.get("kind") == "output" and f3.find("ssc:Real", ns).get("unit") == "N"
    newton = root.find("ssd:Units/ssc:Unit[@name='N']/ssc:BaseUnit", ns)
    assert (newton.get("kg"), newton.get("m"), newton.get("s")) == ("1", "1", "-2")

    from_ssp = run_ssp(package, tmp_path / "ssp", show_progress=False)
    as_unit = load_scenario(scenarios_dir() / "straight-80kmh.toml", [*SHORT, "track.as_unit=true"])
    from_toml = run_scenario(as_unit, tmp_path / "toml", show_progress=False)
    assert from_ssp["wz_vertical_mean"] == from_toml["wz_vertical_mean"]  # bit for bit: the same system
    assert from_ssp["wz_lateral_mean"] == from_toml["wz_lateral_mean"]
    assert from_ssp["safety"]["overall"] == from_toml["safety"]["overall"]  # the report knows the track


def test_the_car_of_fmus_only_rides_as_the_car_with_the_masters_track(tmp_path):
    """The flagship with its track as the Track unit and with the master's own track source: the same Wz."""
    scenario = scenarios_dir() / "straight-80kmh.toml"
    sources = run_scenario(load_scenario(scenario), tmp_path / "sources", show_progress=False)
    unit = run_scenario(load_scenario(scenario, ["track.as_unit=true"]), tmp_path / "unit", show_progress=False)
    for key in ("wz_vertical_mean", "wz_lateral_mean"):
        assert unit[key] == pytest.approx(sources[key], rel=1e-9, abs=0.0)
    assert unit["safety"]["overall"]["max_abs_yq"] == pytest.approx(sources["safety"]["overall"]["max_abs_yq"],
                                                                    rel=1e-9)


def test_a_package_written_by_another_tool_runs(tmp_path):
    from test_master import MASS, COUPLER, P1, P2, foreign_fmu, system

    from railcosim.cosim.master import Master

    mass, coupler = foreign_fmu(tmp_path, "Mass", MASS, []), foreign_fmu(tmp_path, "Coupler", COUPLER, ["-DCOUPLER"])

    def params(p):
        return "".join(f'<ssv:Parameter name="{k}"><ssv:Real value="{v}"/></ssv:Parameter>' for k, v in p.items())

    ssd = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="oscillators">
  <ssd:System name="root">
    <ssd:Elements>
      <ssd:Component name="a" source="resources/Mass.fmu">
        <ssd:Connectors><ssd:Connector name="x" kind="output"/><ssd:Connector name="v" kind="output"/>
          <ssd:Connector name="F_in" kind="input"/></ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="a"><ssv:Parameters>{params(P1)}</ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="b" source="resources/Coupler.fmu">
        <ssd:Connectors><ssd:Connector name="x_in" kind="input"/><ssd:Connector name="v_in" kind="input"/>
          <ssd:Connector name="F_out" kind="output"/></ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="b"><ssv:Parameters>{params(P2)}</ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="x" endElement="b" endConnector="x_in"/>
      <ssd:Connection startElement="a" startConnector="v" endElement="b" endConnector="v_in"/>
      <ssd:Connection startElement="b" startConnector="F_out" endElement="a" endConnector="F_in"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="2.0"/>
</ssd:SystemStructureDescription>"""
    package = tmp_path / "oscillators.ssp"
    with zipfile.ZipFile(package, "w") as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        zf.write(mass, "resources/Mass.fmu")
        zf.write(coupler, "resources/Coupler.fmu")
    summary = run_ssp(package, tmp_path / "out", show_progress=False)
    direct = Master(system((mass, coupler)), 1e-3, record=["a.x"], output_interval=1e-3).run(2.0)
    assert summary["simulated_s"] == pytest.approx(2.0)
    assert summary["final"]["a.x"] == direct["a.x"][-1]
    series, units = read_timeseries(tmp_path / "out" / "timeseries.csv")
    assert units["a.x"] == "m"  # the component's own unit, from its modelDescription
    assert np.ptp(series["a.x"]) > 1e-3  # the masses swing: the run is not of a system at rest


def test_a_package_entry_outside_its_folder_is_refused(tmp_path):
    scenario = load_scenario(scenarios_dir() / "straight-80kmh.toml", SHORT)
    package = export_ssp(scenario, tmp_path / "car.ssp")
    hostile = tmp_path / "hostile.ssp"
    with zipfile.ZipFile(package) as src, zipfile.ZipFile(hostile, "w") as dst:
        for name in src.namelist():
            dst.writestr(name, src.read(name))
        dst.writestr("../../escaped.txt", "outside")
    with pytest.raises(SspError, match="outside the package folder"):
        read_ssp(hostile)
    assert not (tmp_path.parent / "escaped.txt").exists()


def test_a_package_with_the_old_track_component_still_runs(tmp_path):
    """Packages written before the Track unit held the track as a component of type application/x-railcosim-track
    with resources/track.csv; such a package, made here from a new one, runs as the TOML car with the master's own
    track source, bit for bit."""
    import io

    from railcosim.vehicle.ssp import NS, TRACK_TYPE
    from railcosim.vehicle.track_unit import WHEELSETS

    scenario = load_scenario(scenarios_dir() / "straight-80kmh.toml", SHORT)
    new = export_ssp(scenario, tmp_path / "new.ssp")
    with zipfile.ZipFile(new) as zf:
        entries = {n: zf.read(n) for n in zf.namelist()}
    root = etree.fromstring(entries.pop("SystemStructure.ssd"))
    track = root.find(".//ssd:Component[@name='track']", NS)
    with zipfile.ZipFile(io.BytesIO(entries.pop(track.get("source")))) as fmu:
        csv = fmu.read("resources/track.csv")
    values = {p.get("name"): float(p.find("ssv:Real", NS).get("value"))
              for p in track.iterfind(".//ssv:Parameter", NS)}
    rows = [line for line in csv.decode().splitlines() if line and not line.startswith("#")]
    ds = float(rows[2].split(",")[0]) - float(rows[1].split(",")[0])
    old = {"speed": values["speed"], "start": values["start"], "ramp": values["ramp"], "ds": ds,
           **{f"offset.{key}": values[f"wheelset[{k}].offset"] for k, key in enumerate(WHEELSETS, 1)}}
    track.set("type", TRACK_TYPE)
    track.set("source", "resources/track.csv")
    for p in track.iterfind(".//ssv:Parameter", NS):
        p.getparent().remove(p)
    parameters = track.find(".//ssv:Parameters", NS)
    for name, value in old.items():
        etree.SubElement(etree.SubElement(parameters, f"{{{NS['ssv']}}}Parameter", name=name),
                         f"{{{NS['ssv']}}}Real", value=repr(value))
    def old_name(name: str) -> str:  # wheelset[k].q -> <key>.q, the old component's signal names
        k, _, q = name.partition("].")
        return f"{WHEELSETS[int(k.split('[')[1]) - 1]}.{q}"

    for c in list(track.find("ssd:Connectors", NS)):
        if c.get("kind") == "parameter":
            track.find("ssd:Connectors", NS).remove(c)
        else:
            c.set("name", old_name(c.get("name")))
    for c in root.iterfind(".//ssd:Connection[@startElement='track']", NS):
        c.set("startConnector", old_name(c.get("startConnector")))
    assert validate_ssd(root) == []
    package = tmp_path / "old.ssp"
    with zipfile.ZipFile(package, "w") as zf:
        zf.writestr("SystemStructure.ssd", etree.tostring(root, xml_declaration=True, encoding="UTF-8"))
        zf.writestr("resources/track.csv", csv)
        for name, data in entries.items():
            zf.writestr(name, data)
    from_old = run_ssp(package, tmp_path / "old", show_progress=False)
    from_toml = run_scenario(scenario, tmp_path / "toml", show_progress=False)
    assert from_old["wz_vertical_mean"] == from_toml["wz_vertical_mean"]
    assert from_old["wz_lateral_mean"] == from_toml["wz_lateral_mean"]
