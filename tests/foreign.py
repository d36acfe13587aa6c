"""FMUs built in the tests from a few lines of C that share no code with railcosim: as another tool's units would be."""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

from railcosim.fmi.build import fmi_include_dir

C_DIR = Path(__file__).parent / "c"


def foreign_fmu(tmp: Path, name: str, source: str, variables, starts: dict[str, float],
                defines: list[str] | None = None) -> Path:
    """``tmp/<name>.fmu`` from ``tests/c/<source>``; *variables*: (name, value reference, causality, unit) of its
    Reals; parameters and inputs start at *starts* (default 0)."""
    lib = tmp / f"{name}.so"
    subprocess.run(["cc", "-shared", "-fPIC", "-O2", f"-I{fmi_include_dir()}", *(defines or []),
                    str(C_DIR / source), "-o", str(lib)], check=True)
    rows = []
    for n, vr, causality, unit in variables:
        attrs = {"input": ' variability="continuous"', "output": ' variability="continuous" initial="calculated"',
                 "parameter": ' variability="fixed"'}[causality]
        start = f' start="{starts.get(n, 0.0)!r}"' if causality in ("parameter", "input") else ""
        unit_attr = f' unit="{unit}"' if unit else ""
        rows.append(f'<ScalarVariable name="{n}" valueReference="{vr}" causality="{causality}"{attrs}>'
                    f'<Real{unit_attr}{start}/></ScalarVariable>')
    outputs = [k + 1 for k, v in enumerate(variables) if v[2] == "output"]
    units = sorted({v[3] for v in variables if v[3]})
    xml = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{{{name}}}" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{name}" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>{''.join(f'<Unit name="{u}"/>' for u in units)}</UnitDefinitions>
  <ModelVariables>{''.join(rows)}</ModelVariables>
  <ModelStructure><Outputs>{''.join(f'<Unknown index="{i}"/>' for i in outputs)}</Outputs></ModelStructure>
</fmiModelDescription>"""
    fmu = tmp / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.writestr("modelDescription.xml", xml)
        zf.write(lib, f"binaries/linux64/{name}.so")
    return fmu
