"""Building the native FMU: its interface equals the pythonfmu FMU's, the variable table has
one source, builds are reproducible, bad arguments are refused (docs/design.md §7.1, §7.6)."""

from __future__ import annotations

import hashlib
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from fmu_carbody.fmu.interface import PYTHONFMU_VARIABLES, variable_names
from fmu_carbody.fmu.native import CARBODY, build_native_fmu, package, toolchain
from fmu_carbody.fmu.native.controller import SKYHOOK
from fmu_carbody.fmu.native.track import TRACK

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent


def _variables(path):
    md = read_model_description(str(path))
    return {
        v.name: (
            v.valueReference,
            v.type,
            v.causality,
            v.variability,
            v.unit,
            v.start,
            v.min,
            v.max,
        )
        for v in md.modelVariables
        if v.name != "time"
    }, md


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_variables_equal_those_of_the_pythonfmu_fmu(request, pythonfmu_fmu, fmi_version):
    """The public interface of both FMUs is the same: names in value-reference order (those of
    fmu/interface.py), types, causalities, variabilities, units, start values and declared
    ranges (docs/design.md §6.1: both builds refuse the same values). The only
    variables the pythonfmu FMU has besides are those interface.py declares as its own (its
    wrapper's status.state_rejected), after the public ones."""
    native, md = _variables(request.getfixturevalue(f"native_fmu{fmi_version}"))
    python, _ = _variables(pythonfmu_fmu)
    public = variable_names()
    assert list(native) == list(public)  # every public variable, in value-reference order
    assert [name for name, v in sorted(python.items(), key=lambda kv: kv[1][0])] == [
        *public,
        *(v.name for v in PYTHONFMU_VARIABLES),
    ]
    types = {"Float64": "Real", "Int32": "Integer"}  # FMI 3 names of the FMI 2 types
    for name in public:
        vr, typ, causality, variability, unit, start, lo, hi = python[name]
        got = native[name]
        assert got[6:] == (lo, hi), name  # the same spelling: repr of the double
        assert (got[0], types.get(got[1], got[1]), *got[2:5]) == (
            vr,
            typ,
            causality,
            variability,
            unit,
        ), name
        if typ == "Boolean":
            assert str(got[5]).lower() == str(start).lower(), name
        elif start is not None:  # both exact (repr): a master writing starts changes nothing
            assert got[5] == start, name
        else:
            assert got[5] is None, name
    estimate = native["track.estimate_slope"]
    assert estimate[1:4] == ("Boolean", "parameter", "fixed") and str(estimate[5]) == "false"
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    if fmi_version == 2:
        assert md.coSimulation.canInterpolateInputs
    else:
        time = next(v for v in md.modelVariables if v.name == "time")
        assert time.causality == "independent" and time.valueReference == len(native)


def test_default_experiments_are_equal(native_fmu2, native_fmu3, pythonfmu_fmu):
    def experiment(path):
        d = read_model_description(str(path)).defaultExperiment
        return float(d.startTime), float(d.stopTime), float(d.stepSize)

    assert experiment(native_fmu2) == experiment(native_fmu3) == experiment(pythonfmu_fmu)


def test_model_structure_equals_the_pythonfmu_fmu(native_fmu2, pythonfmu_fmu):
    def structure(path):
        md = read_model_description(str(path))
        return [(u.variable.name, sorted(d.name for d in u.dependencies)) for u in md.outputs], [
            u.variable.name for u in md.initialUnknowns
        ]

    assert structure(native_fmu2) == structure(pythonfmu_fmu)


def test_c_header_is_generated_from_the_same_variable_list(native_fmu2):
    with zipfile.ZipFile(native_fmu2) as zf:
        header = zf.read("sources/fmu_variables.h").decode()
        md = zf.read("modelDescription.xml").decode()
    xml = dict(re.findall(r'name="([^"]+)" valueReference="(\d+)"', md))
    assert len(xml) == len(CARBODY.variables())
    pairs = re.findall(r"#define VR_\w+ (\d+)u /\* (\S+) \*/", header)
    assert {name: vr for vr, name in pairs} == xml
    guid = re.search(r'guid="([^"]+)"', md).group(1)
    assert f'#define FMU_INSTANTIATION_TOKEN "{guid}"' in header


@pytest.mark.slow
def test_builds_are_reproducible(tmp_path):
    """The same sources give the same archive, byte for byte (fixed zip timestamps, zig's
    deterministic output)."""
    a = build_native_fmu(tmp_path / "a", 2, platforms=["linux64"])
    b = build_native_fmu(tmp_path / "b", 2, platforms=["linux64"])
    assert a.read_bytes() == b.read_bytes()
    with zipfile.ZipFile(a) as zf:
        assert [n for n in zf.namelist() if n.startswith("binaries/")] == [
            "binaries/linux64/CarbodyVertical.so"
        ]


def test_bad_arguments_are_refused(tmp_path):
    with pytest.raises(ValueError, match="fmi_version = 4"):
        build_native_fmu(tmp_path, 4)
    with pytest.raises(ValueError, match="win32"):
        build_native_fmu(tmp_path, 2, platforms=["win32"])
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OSError, match="not a directory"):
        build_native_fmu(blocker, 2, platforms=["linux64"])


def test_fat_macho_writer_checks_its_slices(tmp_path):
    with pytest.raises(ValueError, match="not a thin 64-bit Mach-O"):
        toolchain.write_fat_macho([b"\x7fELF" + bytes(60)], tmp_path / "x")
    thin = (0xFEEDFACF).to_bytes(4, "little") + (0x01000007).to_bytes(4, "little") + bytes(24)
    with pytest.raises(ValueError, match="same CPU type"):
        toolchain.write_fat_macho([thin, thin], tmp_path / "x")


def test_the_wheel_ships_every_c_source():
    """pyproject's package-data covers every C file and README of the native source folders
    (common/ and one per model; fmu-carbody build compiles them from an installed package)."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    data = config["tool"]["setuptools"]["package-data"]
    native = package.COMMON_DIR.parent
    shipped = set()
    for name, patterns in data.items():
        where = ROOT / name.replace(".", "/")
        shipped |= {p for pattern in patterns for p in where.glob(pattern)}
    files = {p for d in package.SOURCE_DIRS for p in d.iterdir() if p.suffix in (".c", ".h", ".md")}
    assert len(package.SOURCE_DIRS) == 5 and all(d.parent == native for d in package.SOURCE_DIRS)
    assert files and files <= shipped, sorted(map(str, files - shipped))
    for spec in (CARBODY, TRACK, SKYHOOK):
        needed = {spec.path(n) for n in (*spec.sources(2), *spec.sources(3), *spec.headers())}
        assert needed <= shipped


_BUILD_AT_ONCE = """
import hashlib, sys, time, zipfile
from pathlib import Path
from fmu_carbody.fmu.native import ensure_native_fmu
go = Path(sys.argv[2])
while not go.exists():  # both processes start building at the same moment
    time.sleep(0.005)
path = ensure_native_fmu(2, Path(sys.argv[1]))
data = path.read_bytes()
with zipfile.ZipFile(path) as zf:
    assert zf.testzip() is None and "modelDescription.xml" in zf.namelist()
print(path, hashlib.sha256(data).hexdigest())
"""


@pytest.mark.slow
def test_two_processes_building_one_fmu_into_one_cache_get_the_same_valid_fmu(tmp_path):
    """Two processes ask for the same FMU from an empty cache at the same moment, sharing zig's
    cache as concurrent `fmu-carbody build` and `demo` runs do: both build, the last atomic
    rename wins, and each gets a complete FMU with the same bytes (builds are reproducible,
    docs/design.md §7.6)."""
    cache, go = tmp_path / "cache", tmp_path / "go"
    cmd = [sys.executable, "-c", _BUILD_AT_ONCE, str(cache), str(go)]
    procs = [
        subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    go.touch()
    results = [p.communicate(timeout=1800) for p in procs]
    for p, (_, err) in zip(procs, results, strict=True):
        assert p.returncode == 0, err[-3000:]
    (path_a, hash_a), (path_b, hash_b) = (out.split() for out, _ in results)
    assert path_a == path_b and hash_a == hash_b
    final = Path(path_a)
    assert hashlib.sha256(final.read_bytes()).hexdigest() == hash_a
    assert not [p.name for p in final.parent.iterdir() if p.name.startswith(".")]  # no temp
    assert [m.name for m in read_model_description(str(final)).modelVariables][:1] == [
        variable_names()[0]
    ]
