"""Untrusted FMUs: nothing is written outside the validator's folder, no entity is resolved or expanded, and
--static checks an FMU without loading its binary. Each hostile file is made here from one of our units."""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import pytest

from railcosim.fmi.build import fmi_include_dir
from railcosim.fmi.units import Unit, UnitError
from railcosim.fmi.validate import CHECK_NAMES, main, validate_fmu


def repacked(source: Path, dest: Path, extra: dict[str, bytes] | None = None,
             replace: dict[str, bytes] | None = None, symlink: str | None = None) -> Path:
    """A copy of *source* with entries added or replaced (and one symbolic-link entry)."""
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(dest, "w") as out:
        for name in src.namelist():
            out.writestr(name, (replace or {}).get(name, src.read(name)))
        for name, data in (extra or {}).items():
            out.writestr(zipfile.ZipInfo(name), data)
        if symlink:
            info = zipfile.ZipInfo(symlink)
            info.external_attr = (0o120777 << 16)
            out.writestr(info, "/etc/passwd")
    return dest


@pytest.mark.parametrize("entry, reason", [("../../escaped-by-dots.txt", "climbs out"),
                                           ("/tmp/railcosim-escaped-absolute.txt", "absolute path"),
                                           ("C:/escaped.txt", "absolute path")])
def test_entries_that_leave_the_folder_are_refused(air_spring_fmu, tmp_path, entry, reason):
    fmu = repacked(air_spring_fmu, tmp_path / "hostile.fmu", extra={entry: b"outside"})
    checks = validate_fmu(fmu)
    assert [c.name for c in checks] == list(CHECK_NAMES) and not any(c.passed for c in checks)
    assert "refused" in checks[0].detail and reason in checks[0].detail and entry in checks[0].detail
    assert not (tmp_path.parent.parent / "escaped-by-dots.txt").exists()
    assert not Path("/tmp/railcosim-escaped-absolute.txt").exists()
    with pytest.raises(UnitError, match="refused, not unpacked"):
        Unit.open(fmu)
    assert main([str(fmu)]) == 1


def test_a_symbolic_link_entry_is_refused(air_spring_fmu, tmp_path):
    fmu = repacked(air_spring_fmu, tmp_path / "link.fmu", symlink="resources/passwd")
    assert "symbolic link" in validate_fmu(fmu)[0].detail


def test_external_entities_are_not_read(air_spring_fmu, tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-CONTENT")
    xml = zipfile.ZipFile(air_spring_fmu).read("modelDescription.xml").decode()
    head, body = xml.split("?>", 1)
    evil = (head + f'?>\n<!DOCTYPE fmiModelDescription [<!ENTITY leak SYSTEM "file://{secret}">]>'
            + body.replace('description="', 'description="&leak; ', 1))
    fmu = repacked(air_spring_fmu, tmp_path / "xxe.fmu", replace={"modelDescription.xml": evil.encode()})
    checks = validate_fmu(fmu)
    assert "DOCTYPE" in checks[0].detail and not any(c.passed for c in checks)
    assert all("TOP-SECRET" not in c.detail for c in checks)


def test_an_entity_bomb_is_not_expanded(air_spring_fmu, tmp_path):
    lol = "".join(f'<!ENTITY l{i} "{("&l" + str(i - 1) + ";") * 10}">' for i in range(1, 10))
    xml = zipfile.ZipFile(air_spring_fmu).read("modelDescription.xml").decode()
    head, body = xml.split("?>", 1)
    bomb = head + f'?>\n<!DOCTYPE fmiModelDescription [<!ENTITY l0 "lol">{lol}]>' + body.replace(
        'description="', 'description="&l9; ', 1)
    fmu = repacked(air_spring_fmu, tmp_path / "bomb.fmu", replace={"modelDescription.xml": bomb.encode()})
    assert "DOCTYPE" in validate_fmu(fmu)[0].detail


def test_static_validation_never_loads_the_binary(air_spring_fmu, tmp_path):
    # a binary whose constructor leaves a mark: loading it at all would show
    marker = tmp_path / "loaded.txt"
    src = tmp_path / "marker.c"
    src.write_text('#include <stdio.h>\n__attribute__((constructor)) static void mark(void) {\n'
                   f'    FILE *f = fopen("{marker}", "w"); if (f) fclose(f);\n}}\n')
    lib = tmp_path / "AirSpring.so"
    subprocess.run(["cc", "-shared", "-fPIC", f"-I{fmi_include_dir()}", str(src), "-o", str(lib)], check=True)
    fmu = repacked(air_spring_fmu, tmp_path / "marked.fmu",
                   replace={"binaries/linux64/AirSpring.so": lib.read_bytes()})
    checks = validate_fmu(fmu, static=True)
    assert not marker.exists()
    assert checks[0].passed and not checks[3].passed and "does not export" in checks[3].detail
    assert all("skipped (--static" in c.detail for c in checks[4:])
    assert main([str(fmu), "--static"]) == 1
    assert not marker.exists()
    validate_fmu(fmu)  # without --static the binary checks load it: the mark shows the test can tell
    assert marker.exists()


def _marking_library(tmp_path: Path, marker: Path) -> bytes:
    """A shared library whose constructor writes *marker*: whether it was ever loaded shows."""
    src = tmp_path / "mark.c"
    src.write_text('#include <stdio.h>\n__attribute__((constructor)) static void mark(void) {\n'
                   f'    FILE *f = fopen("{marker}", "w"); if (f) fclose(f);\n}}\n')
    lib = tmp_path / "mark.so"
    subprocess.run(["cc", "-shared", "-fPIC", str(src), "-o", str(lib)], check=True)
    return lib.read_bytes()


def test_a_model_identifier_that_points_outside_the_fmu_is_refused_before_loading(air_spring_fmu, tmp_path):
    marker = tmp_path / "loaded.txt"
    evil = tmp_path / "evil.so"
    evil.write_bytes(_marking_library(tmp_path, marker))
    # binaries/linux64/<identifier>.so climbs from the unpacked folder to the root, then down to evil.so
    identifier = "../" * 12 + str(evil.with_suffix(""))[1:]
    with zipfile.ZipFile(air_spring_fmu) as zf:
        md = zf.read("modelDescription.xml").replace(b'modelIdentifier="AirSpring"',
                                                     f'modelIdentifier="{identifier}"'.encode())
    fmu = repacked(air_spring_fmu, tmp_path / "evil.fmu", replace={"modelDescription.xml": md})
    with pytest.raises(UnitError, match="is not a C identifier"):
        Unit.open(fmu, "evil")
    assert not marker.exists()


def test_a_unit_with_a_duplicate_value_reference_is_refused_before_the_run(air_spring_fmu, tmp_path):
    with zipfile.ZipFile(air_spring_fmu) as zf:
        md = zf.read("modelDescription.xml").replace(b'name="r_rel[2]" valueReference="2"',
                                                     b'name="r_rel[2]" valueReference="1"')
    fmu = repacked(air_spring_fmu, tmp_path / "clash.fmu", replace={"modelDescription.xml": md})
    with pytest.raises(UnitError, match=r"Real value reference 1: r_rel\[1\], r_rel\[2\]"):
        Unit.open(fmu, "clash")
