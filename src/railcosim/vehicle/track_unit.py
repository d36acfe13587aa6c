"""The car's track as a unit: a ``Track`` FMU (modelDescription/Track.xml, fmus/Track/track.c) that carries a
track in its ``resources/track.csv``, the parameters that place the car's wheelsets on it, and the connections from
its outputs to the four TrackContact instances (docs/track.md, "The track as a unit").

The unit computes what the Python source ``railcosim.vehicle.car.track_signals`` computes for the same track and
placement (bit for bit here, and within 1e-12 wherever tests/test_track_unit.py runs), so that the car can consist
of FMUs only::

    fmu, parameters, links = track_component(track, placement, out_dir)
    components.append(Component("track", fmu, parameters))
    connections += [Connection(f"track.{output}", f"wheelset{key}.{port}") for output, key, port in links]

Packing another track compiles nothing: the unit's objects come from the build's object cache, only the resource
(and with it the GUID) differs.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

from railcosim.fmi.build import build_unit, parameter_value, read_unit
from railcosim.vehicle.track import TrackIrregularities, write_track_csv

__all__ = ["WHEELSETS", "RESOURCE", "track_csv", "track_fmu", "track_parameters", "track_connections",
           "track_component", "placement_of"]

# the Track unit's wheelset[1..4] are the car's wheelset<bogie><axle> in this order (car.WHEELSETS)
WHEELSETS = ("11", "12", "21", "22")
RESOURCE = "track.csv"  # the file in the FMU's resources/ the unit reads


def track_csv(track: TrackIrregularities) -> bytes:
    """*track* as the unit reads it: the text ``write_track_csv(track, path, unit="m")`` writes, every value the
    shortest decimal that reads back to the same double."""
    with tempfile.TemporaryDirectory(prefix="railcosim-track-") as tmp:
        return write_track_csv(track, Path(tmp) / RESOURCE, unit="m").read_bytes()


def track_fmu(track: TrackIrregularities, out_dir: str | Path, fmu_name: str = "Track.fmu") -> Path:
    """A Track unit that carries *track*, as ``<out_dir>/<fmu_name>``; its parameters' defaults are the unit's."""
    return build_unit("Track", out_dir, resources={RESOURCE: track_csv(track)}, fmu_name=fmu_name)


def track_parameters(placement) -> dict[str, float]:
    """The Track unit's parameters for a ``car.TrackPlacement``: speed (m/s), start (m), ramp (s; a ramp <= 0, no
    fade for track_signals, is 0 for the unit) and the four wheelsets' offsets (m), each checked against the unit's
    range. Raises ValueError for a placement of other wheelsets than the car's four, or a value out of range."""
    offsets = dict(placement.offsets)
    if set(offsets) != set(WHEELSETS):
        raise ValueError(f"the Track unit places the wheelsets {', '.join(WHEELSETS)}; the placement has "
                         f"{', '.join(sorted(offsets)) or 'none'}")
    values = {"speed": placement.speed, "start": placement.start, "ramp": max(float(placement.ramp), 0.0)}
    values.update({f"wheelset[{k}].offset": offsets[key] for k, key in enumerate(WHEELSETS, 1)})
    return {name: parameter_value("Track", name, float(value)) for name, value in values.items()}


def track_connections() -> list[tuple[str, str, str]]:
    """``(Track output, wheelset key, TrackContact input)`` for every output of the unit: its ``wheelset[k].<port>``
    feeds the car's ``wheelset<key>.track.<port>`` (the four irregularities and their rates), read from the two
    modelDescriptions."""
    inputs = {v.name for v in read_unit("TrackContact").variables if v.causality == "input"}
    out = []
    for v in read_unit("Track").variables:
        if v.causality != "output":
            continue
        m = re.fullmatch(r"wheelset\[(\d)\]\.(\w+)", v.name)
        port = f"track.{m.group(2)}"
        if port not in inputs:
            raise ValueError(f"Track output {v.name}: TrackContact has no input {port}")
        out.append((v.name, WHEELSETS[int(m.group(1)) - 1], port))
    return out


def track_component(track: TrackIrregularities, placement, out_dir: str | Path | None = None,
                    fmu_name: str = "Track.fmu") -> tuple[Path, dict[str, float], list[tuple[str, str, str]]]:
    """Everything the car needs to take its track from a unit: the Track FMU carrying *track* (in *out_dir*; without
    one, kept in the build folder by the track's and the unit's content, so that a GA's runs share one), its
    parameters for *placement* (a ``car.TrackPlacement``) and the connections ``(Track output, wheelset key,
    TrackContact input)``: see `track_fmu`, `track_parameters`, `track_connections`."""
    parameters = track_parameters(placement)  # first: a bad placement builds nothing
    if out_dir is not None:
        return track_fmu(track, out_dir, fmu_name), parameters, track_connections()
    import hashlib

    from railcosim.common.paths import build_dir
    from railcosim.fmi.build import _inputs_digest

    text = track_csv(track)
    key = hashlib.sha256(text + _inputs_digest("Track", {}).encode()).hexdigest()[:16]
    fmu = build_dir() / "tracks" / f"Track-{key}.fmu"
    if not fmu.is_file():
        build_unit("Track", fmu.parent, resources={RESOURCE: text}, fmu_name=fmu.name)
    return fmu, parameters, track_connections()


def placement_of(parameters: dict[str, float]) -> dict:
    """The fields of the ``car.TrackPlacement`` that Track parameters give (the inverse of `track_parameters`; a
    dict, since car.py imports this module)."""
    return {"speed": parameters["speed"], "start": parameters["start"], "ramp": parameters["ramp"],
            "offsets": {key: parameters[f"wheelset[{k}].offset"] for k, key in enumerate(WHEELSETS, 1)}}

