"""The host's native master loop (docs/design.md §7.7): the same bits as the Python loop,
errors that name the FMU and the call, FMU log messages on the host's logger, Ctrl-C."""

from __future__ import annotations

import logging
import os
import shutil
import signal
import traceback
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest

from fmu_carbody import VehicleParameters
from fmu_carbody.cosim.control import ControllerFmu, Skyhook
from fmu_carbody.cosim.host import choose_loop, simulate
from fmu_carbody.cosim.native_loop import NativeLoopError, run_blocks

from . import interrupts
from .native_support import HOST_TARGET, build_cached

RUN = {"duration_s": 5.0, "step_s": 1e-3, "progress": False}
#: Each equality and error test runs on the FMI 2.0 and the FMI 3.0 build.
VERSIONS = pytest.mark.parametrize("version", [2, 3])


@pytest.fixture
def native_fmu(request, version):
    """The native CarbodyVertical FMU of the test's FMI ``version``."""
    return request.getfixturevalue(f"native_fmu{version}")


def _equal(a, b) -> None:
    """Every recorded output and the forces of two runs are the same bits."""
    assert a.outputs.keys() == b.outputs.keys()
    for name in a.outputs:
        assert np.array_equal(a.outputs[name], b.outputs[name]), name
    assert np.array_equal(a.forces, b.forces)


@VERSIONS
def test_passive_native_loop_equals_the_python_loop_bit_for_bit(native_fmu, version):
    native = simulate(native_fmu, loop="native", **RUN)
    python = simulate(native_fmu, loop="python", **RUN)
    assert (native.loop, python.loop) == ("native", "python")
    _equal(native, python)
    assert np.ptp(native.outputs["carbody.acc_centre"]) > 0.05  # a real response [m/s²]


@VERSIONS
def test_native_loop_with_parameters_sensors_and_outputs_equals_the_python_loop(
    native_fmu, version
):
    params = VehicleParameters(
        carbody_mass=30e3,
        bending_frequencies=(8.0, 21.0, 40.0),
        bending_damping_ratios=(0.03, 0.02, 0.02),
    )  # 3 modes: the FMU's Integer parameter is set too
    outputs = ("carbody.acc_centre", "sensor.acc[2]", "flex.q[3]", "carbody.vel_bogie2")
    kwargs = {"params": params, "sensors": (3.0, 9.5, 20.0), "outputs": outputs, "seed": 7}
    native = simulate(native_fmu, loop="native", speed_kmh=160.0, **kwargs, **RUN)
    python = simulate(native_fmu, loop="python", speed_kmh=160.0, **kwargs, **RUN)
    _equal(native, python)
    default = simulate(native_fmu, loop="native", **RUN)
    assert not np.array_equal(native.outputs["carbody.acc_centre"], default.outputs[outputs[0]])


@VERSIONS
def test_skyhook_fmu_in_the_native_loop_equals_the_python_skyhook_delayed_one_step(
    native_fmu, version, fmu_cache
):
    law = Skyhook(gain=60e3, force_limit=2e3)  # saturates: the limit is exercised too
    fmu = ControllerFmu.skyhook(law, cache_root=fmu_cache, fmi_version=version)
    assert fmpy.read_model_description(str(fmu.fmu_path)).fmiVersion == f"{version}.0"
    native = simulate(native_fmu, controller=fmu, **RUN)
    python = simulate(native_fmu, controller=law, controller_delay_steps=1, **RUN)
    assert (native.loop, python.loop) == ("native", "python")
    _equal(native, python)
    assert np.max(np.abs(native.forces)) == 2e3
    passive = simulate(native_fmu, **RUN)
    a, b = native.outputs["carbody.acc_centre"], passive.outputs["carbody.acc_centre"]
    assert np.std(a[1000:]) < 0.9 * np.std(b[1000:])  # the skyhook damps the carbody


@VERSIONS
def test_skyhook_fmu_stepped_first_equals_the_undelayed_python_skyhook(
    native_fmu, version, fmu_cache
):
    """Gauss-Seidel, controller first (controller_delay_steps=0): the sampled controller's
    output after its step from t_k is law(v_k), the force of the vehicle's step from t_k —
    the host's undelayed loop, bit for bit (docs/design.md §9.4)."""
    law = Skyhook(gain=60e3, force_limit=2e3)
    fmu = ControllerFmu.skyhook(law, cache_root=fmu_cache, fmi_version=version)
    native = simulate(native_fmu, controller=fmu, controller_delay_steps=0, **RUN)
    python = simulate(native_fmu, controller=law, **RUN)
    assert (native.loop, python.loop) == ("native", "python")
    assert "Gauss-Seidel" in native.controller
    _equal(native, python)
    delayed = simulate(native_fmu, controller=fmu, **RUN)  # Jacobi: not the same run
    assert not np.array_equal(delayed.forces, native.forces)


def test_the_loop_is_chosen_by_fmu_and_controller(
    native_fmu2, native_fmu3, pythonfmu_fmu, fmu_cache
):
    law = Skyhook(40e3)
    fmu = ControllerFmu.skyhook(law, cache_root=fmu_cache)
    assert choose_loop(None, native_fmu2, None) == "native"
    assert choose_loop(None, native_fmu3, None) == "native"
    assert choose_loop(None, native_fmu3, fmu) == "native"
    assert choose_loop(None, native_fmu3, law) == "python"
    assert choose_loop(None, native_fmu2, fmu) == "native"
    assert choose_loop(None, native_fmu2, law) == "python"
    assert choose_loop(None, pythonfmu_fmu, None) == "python"
    with pytest.raises(ValueError, match="Python code, called per step"):
        choose_loop("native", native_fmu2, law)
    with pytest.raises(ValueError, match="pythonfmu FMU"):
        choose_loop("native", pythonfmu_fmu, None)
    with pytest.raises(ValueError, match="runs in the native loop only"):
        choose_loop("python", native_fmu2, fmu)
    with pytest.raises(ValueError, match="loop = 'fast'"):
        choose_loop("fast", native_fmu2, None)
    with pytest.raises(ValueError, match="controller_delay_steps = 2: a ControllerFmu"):
        simulate(native_fmu2, controller=fmu, controller_delay_steps=2, **RUN)


@pytest.mark.slow
def test_summary_records_the_loop(native_fmu2, tmp_path):
    import json

    result = simulate(native_fmu2, transient_s=1.0, **RUN)
    result.save(tmp_path)
    assert json.loads((tmp_path / "summary.json").read_text())["loop"] == "native"


# ------------------------------------------------------------------ bad FMUs
def _replace(fmu: Path, dest: Path, entries: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(dest, "w") as out:
        for item in src.infolist():
            out.writestr(item, entries.get(item.filename, src.read(item.filename)))
    return dest


#: What a version's FMU calls the functions the bad-FMU tests meet, and where its binary is.
CALLS = {
    2: {"instantiate": "fmi2Instantiate", "step": "fmi2DoStep", "platform": fmpy.platform},
    3: {
        "instantiate": "fmi3InstantiateCoSimulation",
        "step": "fmi3DoStep",
        "platform": fmpy.platform_tuple,
    },
}


@pytest.mark.slow
@VERSIONS
def test_a_binary_without_the_fmi_functions_is_named(native_fmu, version, fmu_cache, tmp_path):
    source = tmp_path / "not_fmi.c"
    source.write_text("int not_an_fmu(void) { return 0; }\n")
    lib = build_cached(fmu_cache, "not_fmi.so", [source], HOST_TARGET, shared=True)
    entry = f"binaries/{CALLS[version]['platform']}/CarbodyVertical.so"
    bad = _replace(native_fmu, tmp_path / "Stub.fmu", {entry: lib.read_bytes()})
    what = rf"Stub\.fmu: .*exports no {CALLS[version]['instantiate']}: not an FMI {version}\.0"
    with pytest.raises(NativeLoopError, match=what):
        simulate(bad, loop="native", **RUN)
    _equal(simulate(native_fmu, **RUN), simulate(native_fmu, **RUN))  # the process lives on


@VERSIONS
def test_a_wrong_guid_is_an_instantiate_error_naming_the_fmu(native_fmu, version, tmp_path):
    with zipfile.ZipFile(native_fmu) as zf:
        xml = zf.read("modelDescription.xml").decode()
    guid = fmpy.read_model_description(str(native_fmu)).guid
    wrong = xml.replace(guid, "{00000000-0000-0000-0000-000000000000}")
    bad = _replace(native_fmu, tmp_path / "Guid.fmu", {"modelDescription.xml": wrong.encode()})
    call = CALLS[version]["instantiate"]
    with pytest.raises(NativeLoopError, match=rf"Guid\.fmu: {call} failed: .*(GUID|token)"):
        simulate(bad, loop="native", **RUN)


def _open(fmu_path: Path, tmp_path: Path):
    from fmu_carbody.cosim.host import open_native

    md = fmpy.read_model_description(str(fmu_path))
    unzipdir = fmpy.extract(str(fmu_path), str(tmp_path / "unzipped"))
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    return open_native(unzipdir, md, fmu_path.name, "car"), vrs


@VERSIONS
def test_a_discard_mid_run_stops_the_loop_at_that_step_naming_fmu_and_call(
    native_fmu, version, tmp_path, caplog
):
    fmu, vrs = _open(native_fmu, tmp_path)
    names = [f"track.z[{j}]" for j in range(1, 5)] + [f"track.dz[{j}]" for j in range(1, 5)]
    vr_in = [vrs[n] for n in names] + [vrs["actuator.force[1]"], vrs["actuator.force[2]"]]
    vr_out = [vrs["carbody.acc_centre"]]
    n = 100
    t = np.arange(n + 1) * 1e-3
    U = np.zeros((n + 1, 10))
    U[:, 0] = 1e-3 * np.sin(t)
    U[37, 2] = np.nan  # wheelset 3 at step 37
    Y = np.full((n + 1, 1), -1.0)
    fmu.setup_experiment(0.0, t[-1])
    fmu.enter_initialization()
    fmu.exit_initialization()
    blocks = []
    with caplog.at_level(logging.INFO, logger="fmu_carbody.cosim.host"):
        with pytest.raises(NativeLoopError) as err:
            run_blocks(fmu, None, U, Y, t, 1e-3, vr_in, vr_out, 10, blocks.append, 10)
    fmu.close()
    message = str(err.value)
    step = CALLS[version]["step"]
    assert message.startswith(f"{native_fmu.name}: {step} returned fmi{version}Discard"), message
    assert "at t = 0.037 s (step 37)" in message and "track.z[3]" in message
    assert blocks == [10, 10, 10]  # the blocks before the failing one, and no more
    assert np.all(Y[1:38] != -1.0) and np.all(Y[38:] == -1.0)  # stopped there
    record = [r for r in caplog.records if "refused" in r.getMessage()]
    assert record and record[0].levelno == logging.ERROR
    assert native_fmu.name in record[0].getMessage()


# ------------------------------------------------------------------ Ctrl-C
class _InterruptOnBar:
    """stderr that sends SIGINT to this process when the progress bar first appears (the
    loop has started)."""

    def __init__(self) -> None:
        self.sent = False

    def write(self, text: str) -> int:
        if not self.sent and "step" in text:
            self.sent = True
            os.kill(os.getpid(), signal.SIGINT)
        return len(text)

    def flush(self) -> None:
        pass


def test_ctrl_c_stops_the_native_loop_between_blocks(native_fmu2, monkeypatch):
    stderr = _InterruptOnBar()
    monkeypatch.setattr("sys.stderr", stderr)
    with interrupts.default_int_handler(), pytest.raises(KeyboardInterrupt) as err:
        simulate(native_fmu2, duration_s=60.0, progress=True)
    assert stderr.sent
    frames = [f.name for f in traceback.extract_tb(err.value.__traceback__)]
    assert "run_blocks" in frames  # raised between blocks of the native loop, not after it


@pytest.mark.slow
def test_ctrl_c_during_a_native_cli_run_leaves_no_files(native_fmu2, tmp_path):
    import sys

    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "fmu_carbody.cli", "simulate", "--duration", "600"]
    cmd += ["--fmu", str(native_fmu2), "--out", str(out), "--progress"]
    status, stdout, err = interrupts.interrupted_run(cmd, timeout=120, cwd=tmp_path)
    assert status == 130, err[-3000:]
    assert err.rstrip().endswith("fmu-carbody simulate: interrupted"), err[-3000:]
    assert b"Results saved" not in stdout and not out.exists()
    shutil.rmtree(tmp_path, ignore_errors=True)


# ------------------------------------------------------------------ sanitizers
#: The fuzz cases of the native FMUs' inputs (tests/test_native_robustness.py): (input column,
#: value). Non-finite values are refused with Discard at that step; the huge ones (0.1 Mm of
#: track, 1e300 N) are finite inputs the FMU integrates exactly (docs/design.md §7.4).
FAULTS = [
    (2, "nan"),
    (5, "inf"),
    (9, "-inf"),
    (0, "1e300"),
    (8, "1e300"),
    (6, "-1e-300"),
]


@pytest.fixture(scope="module")
def loop_driver(fmu_cache):
    from fmu_carbody.cosim import native_loop

    from .native_support import DATA, build_sanitized

    loop_c = Path(native_loop.__file__).with_name("loop.c")
    return build_sanitized(
        fmu_cache, "native_loop_driver", [loop_c, DATA / "native_loop_driver.c"], DATA
    )


def _driver_args(driver, fmu_path: Path, tmp_path: Path, n: int) -> list:
    md = fmpy.read_model_description(str(fmu_path))
    unzipdir = Path(fmpy.extract(str(fmu_path), str(tmp_path / "unzipped")))
    version = int(md.fmiVersion[0])
    binary = unzipdir / "binaries" / CALLS[version]["platform"] / "CarbodyVertical.so"
    resources = unzipdir / "resources"
    location = f"{resources}{os.sep}" if version == 3 else resources.as_uri()
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    names = [f"track.z[{j}]" for j in range(1, 5)] + [f"track.dz[{j}]" for j in range(1, 5)]
    vr_in = ",".join(str(vrs[n]) for n in [*names, "actuator.force[1]", "actuator.force[2]"])
    vr_out = ",".join(str(vrs[n]) for n in ("carbody.acc_centre", "bogie1.acc", "carbody.z"))
    return [driver, binary, version, md.guid, location, n], [vr_in, vr_out]


@pytest.mark.slow
@VERSIONS
def test_the_loop_is_clean_under_asan_and_ubsan(native_fmu, version, loop_driver, tmp_path):
    """loop.c with AddressSanitizer + UBSan, driven from C (tests/data/native_loop_driver.c)
    over heap arrays of exactly n + 1 rows: a clean run, a Discard at step 37 and a binary
    without FMI functions (libm), each with every allocation freed (leak check on)."""
    from .native_support import run_sanitized

    head, vrs = _driver_args(loop_driver, native_fmu, tmp_path, 5000)
    step = CALLS[version]["step"]
    clean = run_sanitized([*head, -1, "0", 0, *vrs])
    assert clean.returncode == 0 and clean.stdout.startswith("ok "), clean.stdout + clean.stderr
    assert np.isfinite(float(clean.stdout.split()[1]))
    discard = run_sanitized([*head, 37, "nan", 2, *vrs])
    assert discard.returncode == 0, discard.stderr
    assert discard.stdout.startswith(f"failed step 37 status 2 call {step}"), discard.stdout
    assert "track.z[3]" in discard.stderr  # the FMU's message reached the log callback
    stub = [loop_driver, "libm.so.6", version, "tok", "file:///", 10, -1, "0", 0, *vrs]
    stub = run_sanitized(stub)
    call = CALLS[version]["instantiate"]
    assert stub.returncode == 2 and f"exports no {call}" in stub.stdout, stub.stdout


@pytest.mark.slow
@VERSIONS
@pytest.mark.parametrize(("column", "value"), FAULTS)
def test_the_loop_over_the_fuzz_inputs_is_clean_under_sanitizers(
    native_fmu, version, loop_driver, tmp_path, column, value
):
    """The loop over the native FMU's fuzz inputs at step 400 of 1000 under ASan + UBSan: a
    non-finite input stops it with Discard at that step, naming the input in the FMU's log; a
    huge finite one runs to the end; no sanitizer report, nothing leaked."""
    from .native_support import run_sanitized

    head, vrs = _driver_args(loop_driver, native_fmu, tmp_path, 1000)
    run = run_sanitized([*head, 400, value, column, *vrs])
    assert run.returncode == 0, run.stdout + run.stderr[-3000:]
    if np.isfinite(float(value)):
        assert run.stdout.startswith("ok "), run.stdout + run.stderr[-2000:]
    else:
        step = CALLS[version]["step"]
        assert run.stdout.startswith(f"failed step 400 status 2 call {step}"), run.stdout
        names = ["track.z[{}]", "track.dz[{}]", "actuator.force[{}]"]
        name = names[min(column // 4, 2)].format(column % 4 + 1 if column < 8 else column - 7)
        assert f"{name} = {value}" in run.stderr, run.stderr[-2000:]
