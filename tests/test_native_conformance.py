"""FMI conformance of the native FMUs (issue 16): instance pointers an FMU does not own, a host
whose memory is not zeroed, FMI 3 event mode, and communication points (docs/design.md §7.4).

The first two run C harnesses under AddressSanitizer and UBSan (tests/data/foreign_host.c,
tests/data/garbage_host.c); the others drive the shipped FMUs through fmpy, and the
communication-point rule also the pythonfmu FMU.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi3 import FMU3Slave

from fmu_carbody.fmu.native import CARBODY, package
from fmu_carbody.fmu.native.carbody import carbody_spec
from fmu_carbody.fmu.native.controller import SKYHOOK
from fmu_carbody.fmu.native.track import TRACK
from fmu_carbody.system.fmus import linear_spec

from .fmu_driver import Slave, status
from .native_support import (
    DATA,
    build_sanitized,
    extract_to,
    fe_with_equipment,
    resource_dir,
    run_sanitized,
    slave,
    unpacked,
)
from .native_support import fmi_functions as _fmi_functions
from .system_controllers import linear_controller

#: The native FMUs; "linear" the LinearController of tests.system_controllers (D ≠ 0).
SPECS = {
    "carbody": CARBODY,
    "track": TRACK,
    "skyhook": SKYHOOK,
    "linear": linear_spec(linear_controller()),
}
#: The carbody build of 12 modes and 2 suspended items (issue 17 §4: everything of the
#: conformance issue holds for it), in the tests that take one model at a time.
CARBODY_DATA = carbody_spec(fe_with_equipment(12, 2))
MODELS = {**SPECS, "carbody_data": CARBODY_DATA}
#: The models of the one-model tests; the carbody build in the slow tier but for one cheap test.
MODEL_PARAMS = [*SPECS, pytest.param("carbody_data", marks=pytest.mark.slow)]
FIXTURE = {
    "carbody_data": "carbody_data_fmu",
    "carbody": "native_fmu",
    "track": "track_fmu",
    "skyhook": "skyhook_fmu",
    "linear": "linear_fmu",
}
FMI = [2, 3]
H = 1e-3
#: The communication-point tolerance of docs/design.md §7.4: 16 ulp of |time| + h.
TIME_ULPS = 16 * 2.220446049250313e-16
#: Parameters that keep the track's synthesis small (its grid grows with the period).
START = {
    "carbody": {},
    "carbody_data": {},
    "track": {"track.period": 80.0},
    "skyhook": {},
    "linear": {},
}


def _fmu(request, model: str, fmi_version: int):
    return request.getfixturevalue(f"{FIXTURE[model]}{fmi_version}")


# ------------------------------------------------------------------ foreign, freed, NULL
def _instance_functions(fmi_version: int) -> set[str]:
    """Every exported FMI function that takes an instance pointer."""
    free_standing = {"fmi2GetTypesPlatform", "fmi2GetVersion", "fmi3GetVersion"}
    return {
        f
        for f in _fmi_functions(fmi_version)
        if f not in free_standing and not f.startswith(("fmi2Instantiate", "fmi3Instantiate"))
    }


def _sanitized_libraries(cache, tmp_path, fmi_version: int) -> list:
    libs = []
    for model, spec in MODELS.items():
        src = tmp_path / f"{model}{fmi_version}"
        c_files = package.stage_sources(spec, fmi_version, src)
        name = f"lib{model}_{spec.model_identifier}{fmi_version}.so"
        libs.append(build_sanitized(cache, name, c_files, src, flags=["-shared", "-fPIC"]))
    return libs


def _shipped_libraries(request, tmp_path, fmi_version: int) -> list:
    platform = "linux64" if fmi_version == 2 else "x86_64-linux"
    libs = []
    for model, spec in MODELS.items():
        root = extract_to(_fmu(request, model, fmi_version), tmp_path / f"{model}{fmi_version}")
        libs.append(root / "binaries" / platform / f"{spec.model_identifier}.so")
    return libs


@pytest.mark.slow
@pytest.mark.parametrize("fmi_version", FMI)
@pytest.mark.parametrize("binaries", ["sanitized", "shipped"])
def test_instances_an_fmu_does_not_own_are_errors(
    request, native_cache, tmp_path, monkeypatch, fmi_version, binaries
):
    """Every function of each of the four FMUs that takes an instance, handed NULL, one of
    its own instances already freed, a live instance of each other FMU (before: their shared
    tag let CarbodyVertical's fmi2GetReal read far past a TrackIrregularity instance), a
    pointer into unmapped memory and one to memory that is no instance: Error (FreeInstance:
    nothing), nothing written, no sanitizer report; the foreign instances still work in their
    own FMU. The binaries: ASan + UBSan builds of the sources, and the shipped ones. With the
    four a carbody build (12 modes, 2 suspended items), given its resources/: an instance of
    the beam FMU, the same model identifier, is foreign to it too."""
    if binaries == "sanitized":
        libs = _sanitized_libraries(native_cache, tmp_path, fmi_version)
    else:
        libs = _shipped_libraries(request, tmp_path, fmi_version)
    host = build_sanitized(native_cache, "foreign_host", [DATA / "foreign_host.c"], DATA)
    args = [host, fmi_version]
    for i, (lib, spec) in enumerate(zip(libs, MODELS.values(), strict=True)):
        args += [lib, package.guid(spec)]
        if spec.resources:
            res = resource_dir(spec, tmp_path / f"res{i}")
            monkeypatch.setenv(f"FMU_TEST_RESOURCES_{i}", res)
    run = run_sanitized(args)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    listed = run.stdout.split("functions:")[1].splitlines()[0].split()
    assert sorted(listed) == sorted(_instance_functions(fmi_version))
    n_functions = len(listed)
    # Per FMU: NULL, freed, unmapped, not an instance, and the other FMUs' instances.
    n = len(MODELS)
    assert f"foreign: {n * (4 + n - 1) * n_functions} calls ok" in run.stdout, run.stdout[-2000:]


# ------------------------------------------------------------------ memory that is not zeroed
@pytest.mark.slow
@pytest.mark.parametrize("fmi_version", FMI)
@pytest.mark.parametrize("model", MODEL_PARAMS)
def test_a_host_whose_memory_is_not_zeroed_changes_nothing(
    native_cache, tmp_path, monkeypatch, model, fmi_version
):
    """FMI 2 specifies allocateMemory as calloc-like; a host that passes a malloc-like one
    (here: every byte 0xA5, then 0xFF) must get the very same values after every call of a
    run with steps, an FMU state saved, serialised, restored and stepped again, a reset and a
    second run, as with zeroed memory; FMI 3, where the FMU allocates, with its calloc
    replaced the same way. Before, fmu_create left the list of FMU states, the failure flag
    and the time as the memory held them, and the track FMU's synthesis kept the harmonics
    outside the band from the memory."""
    src = tmp_path / "src"
    c_files = package.stage_sources(MODELS[model], fmi_version, src)
    flags = [f"-DGARBAGE_FMI={fmi_version}"]
    if fmi_version == 3:
        flags.append("-Wl,--wrap=calloc")
    exe = build_sanitized(
        native_cache,
        f"garbage_{model}{fmi_version}",
        [DATA / "garbage_host.c", *c_files],
        src,
        flags=flags,
    )
    if MODELS[model].resources:
        monkeypatch.setenv("FMU_TEST_RESOURCES", resource_dir(MODELS[model], tmp_path / "res"))
    run = run_sanitized([exe, 0xA5, 0xFF])
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-3000:]
    lines = [line for line in run.stdout.splitlines() if line.startswith("garbage:")]
    assert len(lines) == 4, run.stdout  # two fills, options off and on
    n_variables = len(MODELS[model].variables())
    # 4 reads around initialisation, 270 steps and a restore: every variable each time.
    assert all(f": {n_variables * 275} values equal" in line for line in lines), run.stdout


# ------------------------------------------------------------------ FMI 3 event mode
@pytest.mark.parametrize("model", list(MODELS))
def test_event_mode_used_is_refused_at_instantiation(request, model):
    """FMI 3.0 §4.2: eventModeUsed = true is allowed only with hasEventMode = true, otherwise
    the FMU must raise an error. Before, the FMU accepted it, and fmi3EnterStepMode (the way
    out of event mode after exit-initialisation) then returned Error: such an importer could
    not proceed. Now instantiation refuses with a message; without event mode the instance
    steps."""
    path = _fmu(request, model, 3)
    md = read_model_description(str(path))
    assert md.coSimulation.hasEventMode is False
    messages = []

    def log(_env, status_, _category, message):
        messages.append((status_, message.decode()))

    fmu = FMU3Slave(
        guid=md.guid,
        unzipDirectory=unpacked(path),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="events",
    )
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(eventModeUsed=True, logMessage=log)
    ((level, text),) = messages
    assert level == 3 and "eventModeUsed = true" in text and "hasEventMode = false" in text
    fmu.instantiate(eventModeUsed=False, logMessage=log)
    try:
        for name, value in START[model].items():
            fmu.setFloat64(
                [next(v.valueReference for v in md.modelVariables if v.name == name)], [value]
            )
        fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
        event, terminate, early, last = fmu.doStep(0.0, H)
        assert (event, terminate, early, last) == (False, False, False, H)
    finally:
        fmu.terminate()
        fmu.freeInstance()


# ------------------------------------------------------------------ communication points
def _inputs(s, k: int) -> dict:
    """Moving inputs at step k (every Real input of the FMU)."""
    names = [v.name for v in s.md.modelVariables if v.causality == "input"]
    return {n: 0.01 * math.sin(0.05 * k + 0.7 * i) for i, n in enumerate(names)}


def _outputs(s) -> list[str]:
    return [v.name for v in s.md.modelVariables if v.causality == "output"]


def _run(s, k0: int, k1: int, h: float = H, t0: float = 0.0) -> np.ndarray:
    """Steps k0..k1-1 from t = t0 + k h, every one OK; the outputs after each."""
    rows = []
    for k in range(k0, k1):
        s.set(_inputs(s, k))
        assert s.step(t0 + k * h, h) == 0, s.errors()[-1:]
        rows.append(s.get(_outputs(s)))
    return np.array(rows)


def _refused(s, t: float, code: int) -> str:
    """doStep from t is refused with status ``code``; the message."""
    n = len(s.errors())
    assert s.step(t, H) == code
    assert len(s.errors()) == n + 1
    return s.errors()[-1]


@pytest.mark.slow
@pytest.mark.parametrize("fmi_version", FMI)
@pytest.mark.parametrize("model", MODEL_PARAMS)
def test_a_step_from_another_time_is_an_error_and_changes_nothing(request, model, fmi_version):
    """After steps to t = 0.003 s, doStep from 42 s, from an earlier time (a retry without
    restoring a state), from 0, from a time 1e-9 s late or from NaN: Error naming both times,
    nothing changed: the outputs stay, and the run continues bit-identically to an instance
    that was never asked (before: OK, and the track FMU and the slope estimate used the wrong
    t)."""
    path = _fmu(request, model, fmi_version)
    start = {**START[model], **({"track.estimate_slope": True} if model == "carbody" else {})}
    a = slave(path, fmi_version, name="a", start=start)
    ref = slave(path, fmi_version, name="ref", start=start)
    try:
        expected = _run(ref, 0, 10)
        _run(a, 0, 3)
        before = a.get(_outputs(a))
        for t in (42.0, 0.002, 0.0, 0.003 + 1e-9, float("nan")):
            message = _refused(a, t, 3)
            said = "nan" if math.isnan(t) else f"{t:.17g} s"
            assert f"currentCommunicationPoint = {said}" in message.replace("-nan", "nan"), message
            assert f"is not the FMU's time {2 * H + H:.17g} s" in message, message
            assert a.get(_outputs(a)) == before
        np.testing.assert_array_equal(_run(a, 3, 10), expected[3:])
    finally:
        a.close()
        ref.close()


@pytest.mark.slow
@pytest.mark.parametrize("fmi_version", FMI)
@pytest.mark.parametrize("model", MODEL_PARAMS)
def test_communication_points_within_16_ulp_are_the_fmus_time(request, model, fmi_version):
    """A communication point within 16 ulp of |time| + h of the FMU's time is its time (a
    master's rounding: fmpy's t_0 + k Δ, libcosim's nanoseconds); one twice that far is not.
    Measured on both sides of t = 3 h and at a start time of 10 s."""
    path = _fmu(request, model, fmi_version)
    time = 2 * H + H  # the FMU's time after steps from 0, H, 2 H: t + h as the FMU adds
    tolerance = TIME_ULPS * (abs(time) + H)
    for sign in (1, -1):
        near, far = (
            slave(path, fmi_version, start=START[model]),
            slave(path, fmi_version, start=START[model]),
        )
        try:
            _run(near, 0, 3)
            _run(far, 0, 3)
            assert near.step(time + sign * 0.5 * tolerance, H) == 0
            assert _refused(far, time + sign * 2 * tolerance, 3)
        finally:
            near.close()
            far.close()
    late = slave(path, fmi_version, init=False)
    try:
        late.initialize(START[model], t0=10.0)
        assert "is not the FMU's time 10 s" in _refused(late, 0.0, 3)
        _run(late, 0, 3, t0=10.0)
    finally:
        late.close()


def _state(s, fmi_version: int):
    return s.fmu.getFMUstate() if fmi_version == 2 else s.fmu.getFMUState()


def _restore(s, fmi_version: int, state) -> None:
    (s.fmu.setFMUstate if fmi_version == 2 else s.fmu.setFMUState)(state)


def _copy_into(s, other, fmi_version: int, state):
    f, g = s.fmu, other.fmu
    if fmi_version == 2:
        return g.deSerializeFMUstate(f.serializeFMUstate(state))
    return g.deserializeFMUState(f.serializeFMUState(state))


@pytest.mark.slow
@pytest.mark.parametrize("fmi_version", FMI)
@pytest.mark.parametrize("model", MODEL_PARAMS)
def test_a_restored_state_sets_the_time(request, model, fmi_version):
    """A state taken at t = 0.05 s and restored after steps to 0.1 s (in the same instance,
    and deserialised into a fresh one at 0): the next step starts at 0.05 s and retraces the
    first run bit for bit (for the carbody with the slope estimate, whose history the state
    holds); a step from 0.1 s, or from 0 in the fresh instance, is an Error (before: OK)."""
    path = _fmu(request, model, fmi_version)
    start = {**START[model], **({"track.estimate_slope": True} if model == "carbody" else {})}
    a = slave(path, fmi_version, name="a", start=start)
    b = slave(path, fmi_version, name="b", start=start)
    try:
        _run(a, 0, 50)
        state = _state(a, fmi_version)
        first = _run(a, 50, 100)
        _restore(a, fmi_version, state)
        assert f"is not the FMU's time {49 * H + H:.17g} s" in _refused(a, 100 * H, 3)
        np.testing.assert_array_equal(_run(a, 50, 100), first)
        _restore(b, fmi_version, _copy_into(a, b, fmi_version, state))
        _refused(b, 0.0, 3)
        np.testing.assert_array_equal(_run(b, 50, 100), first)
    finally:
        a.close()
        b.close()


def test_the_pythonfmu_fmu_refuses_the_same_communication_points(pythonfmu_fmu, native_fmu2):
    """Both builds of CarbodyVertical agree on which communication points are the FMU's time:
    after three steps, from within 16 ulp (accepted), 42 s, an earlier time, 1e-9 s late, NaN,
    and, after a state taken at 0.05 s is restored, 0.1 s (refused) and 0.05 s (accepted). The
    refusal is fmi2Error with the same message in both (the pythonfmu FMU through its
    wrapper's status.step_rejected, docs/design.md §6.5); both change nothing."""
    time = 2 * H + H  # as the FMU adds
    tolerance = TIME_ULPS * (abs(time) + H)
    answers = {}
    for name, path, refusal in (("native", native_fmu2, 3), ("python", pythonfmu_fmu, 3)):
        s = Slave(path, name=name)
        try:
            _run(s, 0, 3)
            before = s.get(_outputs(s))
            got = []
            for t in (42.0, 0.002, time + 1e-9, float("nan")):
                message = _refused(s, t, refusal)
                assert f"is not the FMU's time {time:.17g} s" in message, message
                got.append(s.get(_outputs(s)) == before)
            assert s.step(time + 0.5 * tolerance, H) == 0
            _run(s, 4, 50)
            state = s.fmu.getFMUstate()
            first = _run(s, 50, 100)
            s.fmu.setFMUstate(state)
            _refused(s, 100 * H, refusal)
            got.append(_run(s, 50, 100).tolist() == first.tolist())
            answers[name] = got
        finally:
            s.close()
    assert answers["native"] == answers["python"] == [True] * 5


def test_a_pythonfmu_state_keeps_the_time(pythonfmu_fmu):
    """The pythonfmu FMU's serialised state holds the FMU's time (format 3): deserialised into
    a fresh instance it sets the time there too."""
    a, b = Slave(pythonfmu_fmu, name="a"), Slave(pythonfmu_fmu, name="b")
    try:
        _run(a, 0, 40)
        blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
        assert b'"format": "CarbodyVertical-state-3"' in bytes(blob)
        b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
        assert status(b.fmu.doStep, 0.0, H) == 3  # the time is the state's, not 0
        np.testing.assert_array_equal(_run(b, 40, 60), _run(a, 40, 60))
    finally:
        a.close()
        b.close()
