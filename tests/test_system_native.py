"""SSP packages in the native loop (docs/design.md §7.7, §9.3, §9.4): the whole package —
track FMU, carbody FMU, controller FMU — coupled in C as a fixed-step Jacobi master equals
libcosim's run of it and the host's Python controller delayed one step, both to 1e-12 of
each signal's largest value; the loop is chosen by the package's FMUs and recorded."""

from __future__ import annotations

import os

import numpy as np
import pytest

from fmu_carbody.system.run import run_libcosim, simulate_system, system_loop
from fmu_carbody.system.ssp import RECORDED, read_ssp, write_ssp

from . import platforms
from .system_controllers import LINEAR_INPUTS, linear_controller

#: libcosim passes step sizes from integer nanoseconds that differ from h in the last bits,
#: which the carbody integrates exactly (docs/design.md §9.3): round-off of the order 1e-13.
TOL = 1e-12


def _rel(a, b) -> float:
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(np.asarray(b)).max())


@pytest.fixture(scope="module")
def passive_ssp(fmu_cache, tmp_path_factory):
    out = tmp_path_factory.mktemp("passive") / "PassiveRide.ssp"
    return write_ssp(out, controller=None, duration_s=15.0, cache_root=fmu_cache)


@pytest.fixture(scope="module")
def linear_ssp(fmu_cache, tmp_path_factory):
    """A package of the native LinearController of tests.system_controllers (3 inputs, D ≠ 0,
    saturating)."""
    out = tmp_path_factory.mktemp("linear") / "Linear.ssp"
    return write_ssp(out, controller=linear_controller(), duration_s=15.0, cache_root=fmu_cache)


def _agree(native, libcosim, python, outputs) -> None:
    assert (native.loop, python.loop, libcosim.loop) == ("native", "python", "libcosim")
    for name in outputs:
        assert _rel(native.outputs[name], libcosim.outputs[name]) <= TOL, name
        assert _rel(native.outputs[name], python.outputs[name]) <= TOL, name
    # The track the native loop read from the track FMU is libcosim's, bit for bit.
    np.testing.assert_array_equal(native.inputs.z, libcosim.inputs.z)
    np.testing.assert_array_equal(native.inputs.chord_slope, libcosim.inputs.chord_slope)


def test_skyhook_package_in_the_native_loop_equals_libcosim_and_the_python_host(
    system_package,
):
    platforms.libcosim()
    native = simulate_system(system_package, outputs=RECORDED)
    python = simulate_system(system_package, outputs=RECORDED, loop="python")
    libcosim = run_libcosim(system_package, outputs=RECORDED)
    _agree(native, libcosim, python, RECORDED)
    # Forces F_k, the controller's outputs at t_k, the last row included (libcosim's record).
    assert _rel(native.forces, libcosim.forces) <= TOL
    assert _rel(native.forces[:-1], python.forces[:-1]) <= TOL
    assert np.abs(native.forces).max() > 1e3  # the skyhook acts
    # Not vacuous: the undelayed host differs by far more than the tolerance.
    undelayed = simulate_system(system_package, outputs=RECORDED, controller_delay_steps=0)
    assert undelayed.loop == "python"
    a, b = native.outputs["carbody.acc_centre"], undelayed.outputs["carbody.acc_centre"]
    assert _rel(a, b) > 1e-4
    assert native.sperling("carbody.acc_centre") == pytest.approx(
        libcosim.sperling("carbody.acc_centre"), rel=1e-12
    )


@pytest.mark.slow
def test_passive_package_in_the_native_loop_equals_libcosim_and_the_python_host(passive_ssp):
    platforms.libcosim()
    native = simulate_system(passive_ssp)
    python = simulate_system(passive_ssp, loop="python")
    libcosim = run_libcosim(passive_ssp)
    _agree(native, libcosim, python, native.outputs)
    np.testing.assert_array_equal(native.forces, 0.0)


@pytest.mark.slow
def test_linear_controller_package_in_the_native_loop_equals_libcosim_and_the_host(linear_ssp):
    """Three controller inputs from three carbody outputs, feedthrough D ≠ 0."""
    platforms.libcosim()
    outputs = ("carbody.acc_centre", "carbody.acc_bogie1", *LINEAR_INPUTS)
    native = simulate_system(linear_ssp, outputs=outputs)
    python = simulate_system(linear_ssp, outputs=outputs, loop="python")
    libcosim = run_libcosim(linear_ssp, outputs=outputs)
    _agree(native, libcosim, python, outputs)
    assert _rel(native.forces, libcosim.forces) <= TOL
    assert np.abs(native.forces).max() > 500.0  # the controller acts (0.93 kN at most)


def test_the_package_loop_is_chosen_by_its_fmus_and_the_coupling(system_package, python_package):
    info = read_ssp(system_package)
    assert system_loop(None, system_package, info) == "native"
    assert system_loop(None, system_package, info, controller_delay_steps=0) == "python"
    assert system_loop("python", system_package, info) == "python"
    with pytest.raises(ValueError, match=r"controller_delay_steps = 0: the native loop couples"):
        system_loop("native", system_package, info, controller_delay_steps=0)
    with pytest.raises(ValueError, match=r"loop = 'fast'"):
        system_loop("fast", system_package, info)
    python_info = read_ssp(python_package)
    assert system_loop(None, python_package, python_info) == "python"
    with pytest.raises(ValueError, match=r"is a pythonfmu FMU; the native loop runs native"):
        system_loop("native", python_package, python_info)


def _with_track_entries(package, dest, entries: dict[str, bytes | None]):
    """``package`` with these entries of its track FMU replaced or added (None: removed)."""
    import io
    import zipfile

    track = "resources/TrackIrregularity.fmu"
    with zipfile.ZipFile(package) as zf:
        inner = io.BytesIO()
        with zipfile.ZipFile(io.BytesIO(zf.read(track))) as src, zipfile.ZipFile(inner, "w") as out:
            for item in src.infolist():
                data = entries.get(item.filename, src.read(item.filename))
                if data is not None:
                    out.writestr(item, data)
            for name, data in entries.items():
                if name not in src.namelist() and data is not None:
                    out.writestr(name, data)
        with zipfile.ZipFile(dest, "w") as out:
            for item in zf.infolist():
                data = inner.getvalue() if item.filename == track else zf.read(item.filename)
                out.writestr(item, data)
    return dest


def _with_track_binary(package, dest, binary: bytes | None):
    """``package`` with its track FMU's binary for this platform replaced (None: removed)."""
    import fmpy

    name = f"binaries/{fmpy.platform}/TrackIrregularity.so"
    return _with_track_entries(package, dest, {name: binary})


def test_a_package_fmu_resource_outside_its_resources_folder_is_refused(system_package, tmp_path):
    """A package is user input: a track FMU entry ``resources/../../x`` (or an absolute path
    under resources/) must not be written outside the extraction folder (a zip slip). It is
    refused naming the entry, nothing lands outside, and the process goes on."""
    from fmu_carbody.system.native import run_native_system

    for k, evil in enumerate(("resources/../../escaped.txt", "resources//tmp/escaped.txt")):
        bad = _with_track_entries(system_package, tmp_path / f"Evil{k}.ssp", {evil: b"owned"})
        with pytest.raises(ValueError, match=r"\(track\): entry .*escaped\.txt.* outside"):
            run_native_system(bad)
    assert not list(tmp_path.glob("**/escaped.txt")) and not os.path.exists("/tmp/escaped.txt")
    assert simulate_system(system_package).loop == "native"


@pytest.mark.slow
def test_a_package_fmu_without_fmi_functions_is_named_by_entry_and_component(
    system_package, fmu_cache, tmp_path
):
    """The track FMU's binary replaced by a library without FMI functions, or missing:
    NativeLoopError naming the package entry, its component and what is wrong; the process
    goes on."""
    from fmu_carbody.cosim.native_loop import NativeLoopError

    from .native_support import HOST_TARGET, build_cached

    source = tmp_path / "not_fmi.c"
    source.write_text("int not_an_fmu(void) { return 0; }\n")
    stub = build_cached(fmu_cache, "not_fmi.so", [source], HOST_TARGET, shared=True).read_bytes()
    bad = _with_track_binary(system_package, tmp_path / "Bad.ssp", stub)
    what = r"resources/TrackIrregularity\.fmu \(track\): .*exports no fmi2Instantiate"
    with pytest.raises(NativeLoopError, match=what):
        simulate_system(bad)
    gone = _with_track_binary(system_package, tmp_path / "NoBinary.ssp", None)
    what = r"\(track\): no binaries/.*/TrackIrregularity\.so: no binary for this platform"
    with pytest.raises(NativeLoopError, match=what):
        simulate_system(gone)
    assert simulate_system(system_package).loop == "native"  # the process lives on


@pytest.mark.slow
def test_ctrl_c_during_a_native_package_run_leaves_no_files(fmu_cache, fmu_env, tmp_path):
    """`simulate --system` of a 1200 s package, SIGINT once the native loop's progress bar is
    up: exit 130 before the run returns (no `Loop:` line), no output folder."""
    import sys

    from . import interrupts

    package = write_ssp(tmp_path / "Long.ssp", duration_s=1200.0, cache_root=fmu_cache)
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "fmu_carbody.cli", "simulate", "--system", str(package)]
    cmd += ["--out", str(out), "--progress"]
    env = {**os.environ, **fmu_env}
    status, stdout, err = interrupts.interrupted_run(cmd, cwd=tmp_path, env=env)
    assert status == 130, err[-3000:]
    assert err.rstrip().endswith("fmu-carbody simulate: interrupted"), err[-3000:]
    assert b"Loop:" not in stdout and b"Results saved" not in stdout
    assert not out.exists()
