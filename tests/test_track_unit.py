"""The Track unit (modelDescription/Track.xml, fmus/Track/track.c): the car's track as an FMU.

Its outputs are what the Python source ``railcosim.vehicle.car.track_signals`` gives for the same track and placement
(every wheelset, value and rate, during and after the fade-in, up to the track's end), on the flagship's kind of
track and on irregular grids of 2 to 300 samples; a missing or malformed resources/track.csv fails fmi2Instantiate
with fmi2Error naming the file and the line; instances with different tracks in one process keep to their own; an
FMU state goes to another instance of the same unit; the resource location is decoded (file: URIs, escapes).
"""

from __future__ import annotations

import ctypes
import importlib.util
import zipfile
from pathlib import Path

import numpy as np
import pytest

from railcosim.fmi.build import BuildError, build_dir, build_unit, read_unit
from railcosim.fmi.units import Unit, UnitError
from railcosim.vehicle.car import WHEELSETS, TrackPlacement, track_signals
from railcosim.vehicle.track import TrackIrregularities, synthetic_track
from railcosim.vehicle.track_unit import track_component, track_connections, track_csv, track_fmu, track_parameters

ROOT = Path(__file__).resolve().parents[1]
PORTS = ("vertical", "alignment", "crossLevel", "gauge")
OUTPUTS = [f"wheelset[{k}].{q}{rate}" for k in range(1, 5) for rate in ("", "Rate") for q in PORTS]
# the car's offsets behind its first wheelset (bogie pivots at +-9.5 m, wheelbase 2.5 m)
CAR_OFFSETS = {"11": 0.0, "12": 2.5, "21": 19.0, "22": 21.5}
RTOL = 1e-12  # of each signal's largest magnitude


def signal_of(output: str) -> str:
    """The track_signals key of a Track output: wheelset[3].gaugeRate -> 21.gaugeRate."""
    k, port = output[len("wheelset["):].split("].")
    return f"{WHEELSETS[int(k) - 1]}.{port}"


def run(fmu: Path, parameters: dict, steps, name: str = "track") -> tuple[np.ndarray, np.ndarray]:
    """Times and outputs (one row each, OUTPUTS' order) at initialisation and after each step of *steps* (s)."""
    with Unit.open(fmu, name) as unit:
        unit.initialize(parameters)
        ports = unit.ports(OUTPUTS)
        times, rows = [unit.time], [np.array(unit.get_reals(ports))]
        for h in steps:
            unit.step(h)
            times.append(unit.time)
            rows.append(np.array(unit.get_reals(ports)))
    return np.array(times), np.array(rows)


def worst_difference(track, placement: TrackPlacement, times: np.ndarray, rows: np.ndarray) -> float:
    """The largest difference of the unit's outputs from track_signals', each relative to its signal's largest
    magnitude."""
    signals = track_signals(track, placement)
    worst = 0.0
    for j, name in enumerate(OUTPUTS):
        expected = signals[signal_of(name)](times)
        scale = np.max(np.abs(expected))
        assert scale > 0, f"{name} never moves: the comparison would show nothing"
        worst = max(worst, float(np.max(np.abs(rows[:, j] - expected)) / scale))
    return worst


def flagship_kind_of_track(length_m: float = 150.0, seed: int = 7) -> TrackIrregularities:
    return synthetic_track("fra", 4, length_m, 0.05, seed,
                           level_factor={"vertical": 2.0, "alignment": 0.1, "cross_level": 0.1, "gauge": 0.1})


@pytest.fixture(scope="module")
def packed(tmp_path_factory):
    """A Track unit carrying a 150 m track of the flagship's kind (another seed than the default's)."""
    track = flagship_kind_of_track()
    out = tmp_path_factory.mktemp("track-unit")
    return track, track_fmu(track, out)


# ------------------------------------------------------------------------------------------- the signals


@pytest.mark.parametrize("ramp", [2.0, 0.0])
def test_outputs_are_the_python_sources_signals_up_to_the_tracks_end(packed, ramp):
    """4 s at 1 ms and 2.5 ms steps (inside and after the 2 s fade-in), the leading wheelset ending within the
    track's tolerance past its end, where both clip to it."""
    track, fmu = packed
    speed, duration = 80 / 3.6, 4.0
    end = track.s[-1] + 0.5e-9 * track.s[-1]  # past the last sample, inside the tolerance: clipped
    steps = [1e-3] * 1000 + [2.5e-3] * 1199
    steps.append(duration - sum(steps))
    steps += [2e-11] * 5  # the last 2e-10 s: the leading wheelset crosses the last sample
    t_end = 0.0
    for h in steps:
        t_end += h
    placement = TrackPlacement(speed=speed, offsets=CAR_OFFSETS, start=end - speed * t_end, ramp=ramp)
    assert placement.start - 21.5 >= track.s[0]
    fmu_path, parameters, _ = track_component(track, placement, fmu.parent, fmu_name="Track-ramp.fmu")
    times, rows = run(fmu_path, parameters, steps)
    assert placement.start + speed * times[-1] > track.s[-1]  # the clipped end was reached
    assert worst_difference(track, placement, times, rows) <= RTOL


@pytest.mark.parametrize("n", [2, 3, 4, 7, 300])
def test_the_spline_is_scipys_on_irregular_grids(n, tmp_path):
    """Samples at random spacings (0.01 to 1 m), the special cases of a line (2) and a parabola (3) included, swept
    by all four wheelsets in 1 s."""
    rng = np.random.default_rng(n)
    s = 5.0 + np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 1.0, n - 1))])
    track = TrackIrregularities(s=s, vertical=rng.normal(0, 1e-3, n), alignment=rng.normal(0, 1e-3, n),
                                cross_level=rng.normal(0, 1e-3, n), gauge=rng.normal(0, 1e-3, n))
    length = s[-1] - s[0]
    offsets = {key: f * length for key, f in zip(WHEELSETS, (0.0, 0.1, 0.2, 0.3))}
    placement = TrackPlacement(speed=0.69 * length, offsets=offsets, start=s[0] + 0.3 * length, ramp=0.3)
    fmu, parameters, _ = track_component(track, placement, tmp_path)
    times, rows = run(fmu, parameters, [1e-3] * 1000)
    assert worst_difference(track, placement, times, rows) <= RTOL


def test_the_file_may_have_blank_lines_comments_crlf_and_blanks_around_fields(packed, tmp_path):
    track, _ = packed
    lines = track_csv(track).decode().splitlines()
    text = "\r\n".join(["", "  # another comment", *lines[:3], "", *[" " + line.replace(",", " , ") for line in
                                                                      lines[3:]]]) + "\r\n"
    fmu = build_unit("Track", tmp_path, resources={"track.csv": text.encode()})
    placement = TrackPlacement(speed=80 / 3.6, offsets=CAR_OFFSETS, start=30.0, ramp=2.0)
    times, rows = run(fmu, track_parameters(placement), [1e-3] * 500)
    assert worst_difference(track, placement, times, rows) <= RTOL


def test_a_wheelset_before_the_track_is_an_error(packed):
    _, fmu = packed
    with Unit.open(fmu, "early") as unit:
        with pytest.raises(UnitError) as e:
            unit.initialize({"start": 10.0})  # wheelset 3 at -9 m, 4 at -11.5 m
    assert "wheelset[3] at s = -9 m is before the track of resources/track.csv, 0 .. 150 m" in str(e.value)
    assert "fmi2ExitInitializationMode returned fmi2Error" in str(e.value)


def test_a_wheelset_past_the_end_is_an_error(packed):
    track, fmu = packed
    with Unit.open(fmu, "late") as unit:
        unit.initialize({"start": track.s[-1] - 0.01, "speed": 10.0})
        with pytest.raises(UnitError) as e:
            unit.step(2e-3)  # 0.02 m further: 1 cm past the end
    assert "fmi2DoStep returned fmi2Error" in str(e.value)
    assert "wheelset[1] at s = 150.01 m is past the end of the track of resources/track.csv" in str(e.value)


# ----------------------------------------------------------------------------------- malformed resources


class Instantiation:
    """fmi2Instantiate of an unpacked FMU with any resource location, every log message kept with its status."""

    def __init__(self, directory: Path):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        md = read_model_description(str(directory))
        self.guid = md.guid.encode()
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=str(directory), modelIdentifier="Track",
                               instanceName="probe")
        self.log: list[tuple[int, str]] = []

    def __call__(self, location: bytes | None) -> list[tuple[int, str]]:
        """The log of one instantiation at *location* (the instance freed); None on success is not in it: see ok."""
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)

        self.log = []

        def logger(env, name, status, category, message, *args):
            self.log.append((status, message.decode().replace("%%", "%").replace("##", "#")))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        component = self.slave.dll.fmi2Instantiate(b"probe", 1, self.guid, location, ctypes.byref(cb), 0, 0)
        self.ok = bool(component)
        if component:
            self.slave.dll.fmi2FreeInstance(component)
        return self.log


def unpacked(fmu: Path, dest: Path) -> Path:
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(dest)
    return dest


HEADER = "s_m,vertical_m,alignment_m,cross_level_m,gauge_m"
ROW = "{s},0.001,0.002,-0.001,0.0005"
MALFORMED = {
    "empty": ("", r"track.csv: no header line \(the file is empty or only comments\)"),
    "only comments": ("# a\n\n# b\n", r"track.csv: no header line"),
    "another header": (f"# x\n{HEADER.replace('gauge_m', 'gauge_mm')}\n",
                       r"track.csv:2: expected the header s_m,vertical_m,alignment_m,cross_level_m,gauge_m .*got "
                       r"'s_m,vertical_m,alignment_m,cross_level_m,gauge_mm'"),
    "a field short": (f"{HEADER}\n{ROW.format(s=0)}\n0.1,0.0,0.0,0.0\n",
                      r"track.csv:3: expected 5 comma-separated values \(s_m, vertical_m, alignment_m, cross_level_m, "
                      r"gauge_m\), got 4"),
    "a field too many": (f"{HEADER}\n{ROW.format(s=0)},7\n", r"track.csv:2: expected 5 comma-separated values .* got 6"),
    "not a number": (f"{HEADER}\n{ROW.format(s=0)}\n\n0.1,0.0,0.0,0.0,abc\n",
                     r"track.csv:4: column 'gauge_m': 'abc' is not a number"),
    "hexadecimal": (f"{HEADER}\n0x0,0,0,0,0\n", r"track.csv:2: column 's_m': '0x0' is not a number"),
    "empty field": (f"{HEADER}\n0,,0,0,0\n", r"track.csv:2: column 'vertical_m': '' is not a number"),
    "nan": (f"{HEADER}\n0,0,nan,0,0\n", r"track.csv:2: column 'alignment_m': 'nan' is not a number"),
    "overflow": (f"{HEADER}\n0,0,0,1e999,0\n", r"track.csv:2: column 'cross_level_m': value is 1e999 \(NaN or "
                                                r"infinite\)"),
    "distance back": (f"{HEADER}\n{ROW.format(s=0)}\n# c\n{ROW.format(s=1)}\n{ROW.format(s=1)}\n",
                      r"track.csv:5: distance 1 m does not increase \(previous row, line 4, is at 1 m\)"),
    "one row": (f"{HEADER}\n{ROW.format(s=0)}\n", r"track.csv:2: track is too short: 1 data row\(s\); need at least 2"),
    "a NUL byte": (f"{HEADER}\n{ROW.format(s=0)}\n\0\n", r"track.csv: is not a text file \(it holds a NUL byte\)"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_a_malformed_track_fails_instantiation_naming_the_file_and_the_line(case, tmp_path):
    text, message = MALFORMED[case]
    fmu = build_unit("Track", tmp_path, resources={"track.csv": text.encode()})
    folder = unpacked(fmu, tmp_path / "unpacked")
    instantiate = Instantiation(folder)
    log = instantiate((folder / "resources").as_uri().encode())
    assert not instantiate.ok
    errors = [m for status, m in log if status == 3]  # fmi2Error
    assert errors, log
    assert str(folder / "resources" / "track.csv") in errors[0]  # the file, with its full path
    import re

    assert re.search(message, errors[0]), errors[0]
    with pytest.raises(UnitError, match=f"fmi2Instantiate failed for 'x'; its log:\n.*{message}"):
        Unit.open(fmu, "x")


def test_a_missing_track_fails_instantiation_naming_the_file(tmp_path):
    fmu = build_unit("Track", tmp_path, resources={"other.csv": b""})
    with pytest.raises(UnitError, match=r"resources/track.csv: cannot be opened \(no such file\): the Track unit reads "
                                        r"its track from resources/track.csv in its FMU"):
        Unit.open(fmu, "x")


@pytest.mark.parametrize("form", ["as_uri", "localhost", "one slash", "plain path", "trailing slash"])
def test_the_resource_location_is_decoded(form, tmp_path):
    """A folder whose name needs escapes (a space, a '%', a non-ASCII letter) in the forms importers pass."""
    fmu = build_unit("Track", tmp_path)
    folder = unpacked(fmu, tmp_path / "a b%c ü")
    resources = folder / "resources"
    quoted = resources.as_uri()[len("file://"):]
    location = {"as_uri": resources.as_uri(), "localhost": f"file://localhost{quoted}", "one slash": f"file:{quoted}",
                "plain path": str(resources), "trailing slash": resources.as_uri() + "/"}[form]
    instantiate = Instantiation(folder)
    log = instantiate(location.encode())
    assert instantiate.ok, log


@pytest.mark.parametrize("location", [None, b"", b"http://host/resources", b"file://host/resources", b"resources",
                                      b"file:///no/such/folder/", b"file:///bad%2/", b"file:///bad%00/"])
def test_a_location_without_the_track_fails_with_a_message(location, tmp_path):
    folder = unpacked(build_unit("Track", tmp_path), tmp_path / "unpacked")
    instantiate = Instantiation(folder)
    log = instantiate(location)
    assert not instantiate.ok
    assert [status for status, _ in log] == [3], log  # one fmi2Error, with its message
    assert log[0][1]


def test_resources_for_a_unit_that_reads_none_are_refused(tmp_path):
    with pytest.raises(BuildError, match="unit AirSpring reads no resources"):
        build_unit("AirSpring", tmp_path, resources={"track.csv": b""})
    with pytest.raises(BuildError, match="must be a relative '/'-separated path"):
        build_unit("Track", tmp_path, resources={"../track.csv": b""})


# ------------------------------------------------------------------------------- instances and FMU state


def test_two_instances_with_different_tracks_in_one_process_keep_to_their_own(packed, tmp_path):
    track_a, fmu_a = packed
    track_b = flagship_kind_of_track(seed=8)
    fmu_b = track_fmu(track_b, tmp_path)
    placement = TrackPlacement(speed=80 / 3.6, offsets=CAR_OFFSETS, start=30.0, ramp=1.0)
    parameters = track_parameters(placement)
    a, b = Unit.open(fmu_a, "a"), Unit.open(fmu_b, "b")
    try:
        for unit in (a, b):
            unit.initialize(parameters)
        pa, pb = a.ports(OUTPUTS), b.ports(OUTPUTS)
        times, rows_a, rows_b = [], [], []
        for _ in range(1500):  # interleaved calls
            a.step(1e-3)
            b.step(1e-3)
            times.append(a.time)
            rows_a.append(np.array(a.get_reals(pa)))
            rows_b.append(np.array(b.get_reals(pb)))
    finally:
        a.free()
        b.free()
    times = np.array(times)
    assert worst_difference(track_a, placement, times, np.array(rows_a)) <= RTOL
    assert worst_difference(track_b, placement, times, np.array(rows_b)) <= RTOL
    assert np.max(np.abs(np.array(rows_a) - np.array(rows_b))) > 1e-4  # the tracks differ, and so do the outputs


def test_an_fmu_state_goes_to_another_instance_of_the_same_unit(packed, tmp_path):
    track, fmu = packed
    placement = TrackPlacement(speed=80 / 3.6, offsets=CAR_OFFSETS, start=30.0, ramp=2.0)
    parameters = track_parameters(placement)
    with Unit.open(fmu, "first") as first, Unit.open(fmu, "second") as second:
        first.initialize(parameters)
        for _ in range(1200):
            first.step(1e-3)
        state = first.slave.getFMUstate()
        blob = first.slave.serializeFMUstate(state)
        first.slave.freeFMUstate(state)
        t0, ports = first.time, first.ports(OUTPUTS)
        expected = []
        for _ in range(1500):  # into the end of the fade and past it
            first.step(1e-3)
            expected.append(np.array(first.get_reals(ports)))
        second.initialize({"start": 40.0})  # another place: the state brings its own
        restored = second.slave.deSerializeFMUstate(blob)
        second.slave.setFMUstate(restored)
        second.slave.freeFMUstate(restored)
        second.time = t0
        got = []
        for _ in range(1500):
            second.step(1e-3)
            got.append(np.array(second.get_reals(second.ports(OUTPUTS))))
        assert np.array_equal(np.array(got), np.array(expected))  # bit for bit

        # a unit with another track is another build: its state is refused, with the reason
        with Unit.open(track_fmu(flagship_kind_of_track(seed=9), tmp_path), "other") as other:
            other.initialize(parameters)
            with pytest.raises(Exception):
                other.slave.deSerializeFMUstate(blob)
            assert any("the state is not one of this build of Track" in line for line in other.log)


# --------------------------------------------------------------------------------- the packing and the build


def test_track_component_gives_the_unit_its_placement_and_the_car_its_connections(packed, tmp_path):
    track, _ = packed
    placement = TrackPlacement(speed=80 / 3.6, offsets=CAR_OFFSETS, start=21.5, ramp=-1.0)
    fmu, parameters, connections = track_component(track, placement, tmp_path)
    assert fmu.is_file() and zipfile.ZipFile(fmu).read("resources/track.csv") == track_csv(track)
    assert parameters == {"speed": 80 / 3.6, "start": 21.5, "ramp": 0.0, "wheelset[1].offset": 0.0,
                          "wheelset[2].offset": 2.5, "wheelset[3].offset": 19.0, "wheelset[4].offset": 21.5}
    # every output feeds the same-named track input of its wheelset, and every wheelset's track inputs are fed
    assert sorted(c[0] for c in connections) == sorted(OUTPUTS)
    contact_inputs = {v.name for v in read_unit("TrackContact").variables if v.name.startswith("track.")}
    for key in WHEELSETS:
        assert {port for _, k, port in connections if k == key} == contact_inputs
    assert all(port == "track." + output.split("].")[1] for output, _, port in connections)
    assert ("wheelset[3].crossLevelRate", "21", "track.crossLevelRate") in connections
    assert connections == track_connections()
    from railcosim.vehicle import track_unit

    assert track_unit.WHEELSETS == WHEELSETS  # the unit's wheelset[1..4] are the car's, in its order
    with pytest.raises(ValueError, match="places the wheelsets 11, 12, 21, 22"):
        track_parameters(TrackPlacement(speed=1.0, offsets={"11": 0.0}, start=0.0, ramp=0.0))
    with pytest.raises(ValueError, match="speed = -1.0 m/s is outside its physical range"):
        track_parameters(TrackPlacement(speed=-1.0, offsets=CAR_OFFSETS, start=0.0, ramp=0.0))


def test_another_track_compiles_nothing_and_changes_only_the_resource_and_the_guid(packed, tmp_path):
    _, fmu = packed
    objects = build_dir() / "cache" / "objects"
    before = set(objects.iterdir())
    other = track_fmu(flagship_kind_of_track(seed=10), tmp_path)
    assert set(objects.iterdir()) == before  # every object from the cache
    a, b = zipfile.ZipFile(fmu), zipfile.ZipFile(other)
    assert a.namelist() == b.namelist()
    differ = {n for n in a.namelist() if a.read(n) != b.read(n)}
    assert differ == {"modelDescription.xml", "resources/track.csv", "sources/unit_start_values.c",
                      "binaries/linux64/Track.so"}
    from fmpy import read_model_description

    guids = [read_model_description(str(f)).guid for f in (fmu, other)]
    assert guids[0] != guids[1]
    text = [a.read("modelDescription.xml").decode(), b.read("modelDescription.xml").decode()]
    assert text[0].replace(guids[0], "G") == text[1].replace(guids[1], "G")


def test_the_default_unit_carries_the_flagships_track():
    """fmus/Track/resources/track.csv is what tools/make_default_track.py writes now (run it after changing the
    flagship's track or the format)."""
    spec = importlib.util.spec_from_file_location("make_default_track", ROOT / "tools" / "make_default_track.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    assert (ROOT / "fmus" / "Track" / "resources" / "track.csv").read_bytes() == tool.default_csv(), \
        "fmus/Track/resources/track.csv is stale: run python tools/make_default_track.py"


def test_the_default_unit_runs_alone_over_its_default_experiment(tmp_path):
    from fmpy import simulate_fmu

    fmu = build_unit("Track", tmp_path)
    result = simulate_fmu(str(fmu), output=["wheelset[4].vertical", "wheelset[1].verticalRate"])
    assert result["time"][-1] == pytest.approx(4.0)
    assert result["wheelset[4].vertical"][0] == 0.0 and np.ptp(result["wheelset[4].vertical"]) > 1e-4
