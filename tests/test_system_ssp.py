"""The SSP package (docs/design.md §9.3, §9.4): its structure against the SSP 1.0 schema and
the FMUs' interfaces, its runs in libcosim, fmpy and the project's host, and their agreement.

The agreement the issue asks: a libcosim run of the package equals the host's run with the
Python Skyhook controller delayed one step (the coupling of a fixed-step Jacobi master with a
sampled controller FMU) to 1e-9; measured 2.6e-13 of the largest value (libcosim passes step
sizes that differ from the host's h in the last bits, which the carbody FMU integrates exactly).
"""

from __future__ import annotations

import importlib.util
import re
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description

from fmu_carbody.cosim.control import Skyhook
from fmu_carbody.cosim.host import DEFAULT_OUTPUTS, simulate
from fmu_carbody.model.parameters import VehicleParameters
from fmu_carbody.system.ssp import (
    COMPONENTS,
    NS,
    RECORDED,
    PickledController,
    connections,
    read_ssp,
    validate_ssd,
    write_ssp,
)

from . import platforms
from .ssp_edits import edit_pickle as _edit_pickle
from .ssp_edits import edited as _edited
from .ssp_edits import half as _half
from .ssp_edits import marking_package
from .ssp_edits import set_parameter as _set

FORCE_NAMES = ("actuator.force[1]", "actuator.force[2]")

DURATION = 30.0  # transient 10.36 s + a 19.6 s comfort window (a period of the track)


@pytest.fixture(scope="session")
def package(system_package):
    return system_package


@pytest.fixture(scope="session")
def host_active(package):
    """The project's host: Python track and Skyhook, delayed one step (the Python loop; the
    default for this package of native FMUs is the native loop, tests/test_system_native.py)."""
    from fmu_carbody.system.run import simulate_system

    return simulate_system(package, outputs=RECORDED, loop="python")


@pytest.fixture(scope="session")
def libcosim_run(package):
    platforms.libcosim()
    from fmu_carbody.system.run import run_libcosim

    return run_libcosim(package, outputs=RECORDED)


def _rel(a, b):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(np.asarray(b)).max())


# ------------------------------------------------------------------ structure
def test_ssd_validates_against_the_ssp_schema_and_fmpy_reads_it(package):
    from fmpy.ssp.ssd import read_ssd, read_ssv

    with zipfile.ZipFile(package) as zf:
        names = set(zf.namelist())
        validate_ssd(zf.read("SystemStructure.ssd"))
    assert {f"resources/{f}" for f in COMPONENTS.values()} <= names
    ssd = read_ssd(str(package), validate=True)  # fmpy validates the SSD and the SSVs too
    components = {c.name: c for c in ssd.system.elements}
    assert set(components) == set(COMPONENTS)
    for name, c in components.items():
        assert c.source == f"resources/{COMPONENTS[name]}"
        assert [b.source for b in c.parameterBindings] == [f"resources/{name}.ssv"]
        read_ssv(str(package), resource=f"resources/{name}.ssv", validate=True)
    got = {
        (c.startElement, c.startConnector, c.endElement, c.endConnector)
        for c in ssd.system.connections
    }
    assert got == set(connections()) and len(got) == 12


def test_schema_refuses_a_broken_ssd():
    bad = f'<ssd:SystemStructureDescription xmlns:ssd="{NS["ssd"]}" version="1.0"/>'.encode()
    with pytest.raises(ValueError, match=r"does not validate against SSP 1\.0"):
        validate_ssd(bad)


def test_connectors_are_variables_of_the_fmus_with_the_right_causality(package, tmp_path):
    with zipfile.ZipFile(package) as zf:
        zf.extractall(tmp_path)
    md = {c: read_model_description(str(tmp_path / "resources" / f)) for c, f in COMPONENTS.items()}
    var = {c: {v.name: v for v in m.modelVariables} for c, m in md.items()}
    for a, ca, b, cb in connections():
        assert var[a][ca].causality == "output" and var[b][cb].causality == "input", (ca, cb)
        assert var[a][ca].unit == var[b][cb].unit, (ca, cb)


def test_parameter_values_reproduce_the_run(package):
    run = read_ssp(package)
    assert run.params == VehicleParameters() and run.sensors == (0.0, 12.25, 24.5)
    assert (run.speed_kmh, run.duration_s, run.step_s) == (200.0, DURATION, 1e-3)
    assert run.spectrum == "german_high" and run.seed == 0
    assert run.controller == Skyhook(40e3, 10e3)
    from fmu_carbody.cosim.host import profile_period

    assert run.period_m == profile_period(None, 200.0, DURATION, 1e-3)
    assert run.transient_s == pytest.approx(10.36, abs=1e-12)


def test_read_ssp_names_the_problem(tmp_path, package):
    not_zip = tmp_path / "x.ssp"
    not_zip.write_text("hello")
    with pytest.raises(ValueError, match="not a zip file"):
        read_ssp(not_zip)
    edited = tmp_path / "edited.ssp"
    with zipfile.ZipFile(package) as src, zipfile.ZipFile(edited, "w") as dst:
        for item in src.namelist():
            data = src.read(item)
            if item == "resources/track.ssv":
                data = data.replace(
                    b'name="bogie.half_spacing">\n      <ssv:Real value="8.75"',
                    b'name="bogie.half_spacing">\n      <ssv:Real value="8.5"',
                )
            dst.writestr(item, data)
    with pytest.raises(ValueError, match=r"track's bogie\.half_spacing = 8\.5 differs"):
        read_ssp(edited)


def _without_connection(connector):
    """Drop the SSD connection whose start connector is ``connector``."""
    pattern = rb"\s*<ssd:Connection [^>]*startConnector=\"" + re.escape(connector.encode())
    return lambda ssd: re.sub(pattern + rb"\"[^>]*/>", b"", ssd)


def _no_controller(ssd):
    """Drop the four connections of the controller."""
    for connector in ("carbody.vel_bogie1", "carbody.vel_bogie2", *FORCE_NAMES):
        ssd = _without_connection(connector)(ssd)
    return ssd


def _without_component(name):
    pattern = rb"\s*<ssd:Component name=\"" + name.encode() + rb"\".*?</ssd:Component>"
    return lambda ssd: re.sub(pattern, b"", ssd, flags=re.S)


@pytest.mark.parametrize(
    ("drop", "message"),
    [
        (
            "resources/controller.ssv",
            r"resources/controller\.ssv: the controller component's SSV file .* not in the package",
        ),
        (
            "resources/SkyhookController.fmu",
            r"resources/SkyhookController\.fmu: the controller component's FMU .* not in the",
        ),
        (
            "resources/CarbodyVertical.fmu",
            r"resources/CarbodyVertical\.fmu: the carbody component's FMU .* not in the package",
        ),
    ],
)
def test_read_ssp_refuses_a_declared_component_without_its_files(tmp_path, package, drop, message):
    """The SSD declares the controller: without its SSV the host must not run passive, without
    its FMU it must not run active (the package is no longer what tools run)."""
    bad = _edited(package, tmp_path / "bad.ssp", drop=[drop])
    with pytest.raises(ValueError, match=message):
        read_ssp(bad)


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ("SystemStructure.ssd", r"SystemStructure\.ssd is not well-formed XML: .*line \d+"),
        ("resources/track.ssv", r"resources/track\.ssv: not well-formed XML: .*line \d+"),
        (
            "resources/CarbodyVertical.fmu",
            r"CarbodyVertical\.fmu: the carbody .*\(not a zip file\)",
        ),
        ("resources/SkyhookController.fmu", r"SkyhookController\.fmu: the controller .* not a"),
    ],
)
def test_read_ssp_names_a_damaged_entry(tmp_path, package, entry, message):
    bad = _edited(package, tmp_path / "bad.ssp", edit={entry: _half})
    with pytest.raises(ValueError, match=message) as info:
        read_ssp(bad)
    assert str(info.value).startswith(f"{bad}: ")


@pytest.mark.parametrize(
    ("base", "message"),
    [
        (
            b"0.00101",
            r"baseStepSize = 0\.00101 s differs from track\.step = 0\.001 s in "
            r"resources/track\.ssv: the track's chord slope track\.dz is over track\.step",
        ),
        (b"fast", r"SystemStructure\.ssd: baseStepSize = 'fast': not a number"),
    ],
)
def test_read_ssp_refuses_a_master_step_other_than_track_step(tmp_path, package, base, message):
    """libcosim steps with the annotation's step, the track FMU's chord is over track.step: a 1 %
    difference would run (and differ from the host by 1 %) without this check."""
    ssd = "SystemStructure.ssd"
    edit = {ssd: lambda b: b.replace(b'baseStepSize="0.001"', b'baseStepSize="' + base + b'"')}
    with pytest.raises(ValueError, match=message):
        read_ssp(_edited(package, tmp_path / "bad.ssp", edit=edit))


TRACK_SSV = "resources/track.ssv"


@pytest.mark.parametrize(
    ("entry", "edit", "message"),
    [
        (
            TRACK_SSV,
            _set("vehicle.speed", b'Real value="-200.0"'),
            r"resources/track\.ssv: vehicle\.speed = -200\.0: must be a positive, finite speed",
        ),
        (
            TRACK_SSV,
            _set("track.seed", b'Integer value="-3"'),
            r"resources/track\.ssv: track\.seed = -3: must be an Integer in 0\.\.2\^31 - 1",
        ),
        (
            TRACK_SSV,
            _set("track.seed", b'Real value="1.5"'),
            r"resources/track\.ssv: track\.seed = 1\.5: must be an Integer",
        ),
        (
            TRACK_SSV,
            _set("track.step", b'Real value="0.0"'),
            r"resources/track\.ssv: track\.step = 0\.0: must be a positive",
        ),
        (
            TRACK_SSV,
            _set("track.max_frequency", b'Real value="INF"'),
            r"resources/track\.ssv: track\.max_frequency = inf: must be a positive, finite",
        ),
        (
            TRACK_SSV,
            _set("track.period", b'Real value="5000.0"'),
            r"resources/track\.ssv: track\.period = 5000\.0 m: the comfort window, one period "
            r"at vehicle\.speed = 200\.0 km/h \(90 s\), must fit in the run's 30\.0 s",
        ),
        (
            "resources/controller.ssv",
            _set("skyhook.gain", b'Real value="-1.0"'),
            r"resources/controller\.ssv: skyhook\.gain = -1\.0: skyhook gain must be",
        ),
        (
            "SystemStructure.ssd",
            lambda b: b.replace(b'stopTime="30.0"', b'stopTime="-5.0"'),
            r"DefaultExperiment stopTime = -5\.0: must be after startTime = 0\.0 s",
        ),
        (
            "SystemStructure.ssd",
            lambda b: b.replace(b'stopTime="30.0"', b'stopTime="30.0005"'),
            r"stopTime - startTime = 30\.0005 s: must be a whole number of steps of 0\.001 s",
        ),
    ],
)
def test_read_ssp_checks_the_run_values_naming_the_entry(tmp_path, package, entry, edit, message):
    """Every value of the run fails in read_ssp, before a run, naming the file it is in
    (simulate --system and the container used to fail later, or not at all)."""
    bad = _edited(package, tmp_path / "bad.ssp", edit={entry: edit})
    with zipfile.ZipFile(bad) as zf:
        assert zf.read(entry) != zipfile.ZipFile(package).read(entry)  # the edit took
    with pytest.raises(ValueError, match=message) as info:
        read_ssp(bad)
    assert str(info.value).startswith(f"{bad}: ")


def test_read_ssp_takes_the_components_from_the_ssd(tmp_path, package, passive_package):
    ssd = "SystemStructure.ssd"
    # A controller's SSV in a passive package (its SSD has no controller component).
    with zipfile.ZipFile(package) as zf:
        ssv = zf.read("resources/controller.ssv")
    extra = _edited(passive_package, tmp_path / "a.ssp", add={"resources/controller.ssv": ssv})
    with pytest.raises(ValueError, match=r"resources/controller\.ssv: belongs to no component"):
        read_ssp(extra)
    # The controller component removed from the SSD, its connections kept ...
    cut = _edited(package, tmp_path / "b.ssp", edit={ssd: _without_component("controller")})
    with pytest.raises(ValueError, match=r"unexpected \['carbody: carbody\.vel_bogie1 → contr"):
        read_ssp(cut)
    # ... and removed too: its FMU and SSV are left over.
    cut = _edited(
        package,
        tmp_path / "b.ssp",
        edit={ssd: lambda b: _no_controller(_without_component("controller")(b))},
    )
    with pytest.raises(ValueError, match=r"SkyhookController\.fmu: belongs to no component"):
        read_ssp(cut)
    # A connection missing: the force of the second actuator never reaches the carbody.
    short = _edited(
        package, tmp_path / "c.ssp", edit={ssd: _without_connection("actuator.force[2]")}
    )
    with zipfile.ZipFile(short) as zf:
        validate_ssd(zf.read(ssd))  # still a valid SSD
    with pytest.raises(
        ValueError, match=r"connections differ .* missing \['controller: actuator\.force\[2\] →"
    ):
        read_ssp(short)
    # A controller component and no controller connections at all.
    none = _edited(package, tmp_path / "d.ssp", edit={ssd: _no_controller})
    with pytest.raises(ValueError, match="connections differ"):
        read_ssp(none)
    # The sources the SSD names are used: an FMU stored under another name runs.
    moved = _edited(
        package,
        tmp_path / "e.ssp",
        drop=["resources/SkyhookController.fmu"],
        edit={ssd: lambda b: b.replace(b"resources/SkyhookController.fmu", b"resources/c.fmu")},
        add={"resources/c.fmu": zipfile.ZipFile(package).read("resources/SkyhookController.fmu")},
    )
    assert read_ssp(moved).fmus["controller"] == "resources/c.fmu"
    assert read_ssp(moved).controller == read_ssp(package).controller


def test_write_ssp_refuses_bad_arguments_before_building(tmp_path):
    with pytest.raises(ValueError, match="speed_kmh = -1"):
        write_ssp(tmp_path / "a.ssp", speed_kmh=-1.0)
    with pytest.raises(ValueError, match="controller = 'pid': give a Skyhook"):
        write_ssp(tmp_path / "a.ssp", controller="pid")
    with pytest.raises(ValueError, match="seed = -3"):
        write_ssp(tmp_path / "a.ssp", seed=-3)
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------ runs and agreement
def test_run_libcosim_raises_runtime_error_when_libcosim_refuses(package, tmp_path):
    """A controller FMU without binaries passes read_ssp (its modelDescription is there) but
    libcosim cannot load it: RuntimeError as documented, not libcosimpy's AssertionError."""
    platforms.libcosim()
    import io

    from fmu_carbody.system.run import run_libcosim

    def no_binaries(data):
        out = io.BytesIO()
        with zipfile.ZipFile(io.BytesIO(data)) as src, zipfile.ZipFile(out, "w") as dst:
            for item in src.namelist():
                if not item.startswith("binaries/"):
                    dst.writestr(item, src.read(item))
        return out.getvalue()

    bad = _edited(
        package, tmp_path / "bad.ssp", edit={"resources/SkyhookController.fmu": no_binaries}
    )
    read_ssp(bad)  # the package itself is well formed
    with pytest.raises(RuntimeError, match=r"libcosim cannot load .*bad\.ssp: "):
        run_libcosim(bad)


@pytest.mark.slow
def test_libcosim_run_equals_the_host_with_a_one_step_delay(libcosim_run, host_active, package):
    for name in RECORDED:
        assert _rel(libcosim_run.outputs[name], host_active.outputs[name]) <= 1e-9, name
    # The forces of step k, held over [t_k, t_k+1] (the host repeats the last on the last row).
    assert _rel(libcosim_run.forces[:-1], host_active.forces[:-1]) <= 1e-9
    np.testing.assert_allclose(libcosim_run.inputs.z, host_active.inputs.z, rtol=0, atol=1e-15)
    # The delay is what makes them equal: without it the centre acceleration differs by 2.7e-3
    # of the signal (measured; the order of the controller's phase lag ω h at the bounce).
    from fmu_carbody.system.run import simulate_system

    undelayed = simulate_system(package, outputs=RECORDED, controller_delay_steps=0)
    assert (
        _rel(libcosim_run.outputs["carbody.acc_centre"], undelayed.outputs["carbody.acc_centre"])
        > 1e-3
    )


@pytest.mark.slow
def test_skyhook_package_lowers_wz_at_the_centre_like_the_host_example(
    libcosim_run, host_active, fmu_path
):
    """Passive (the host, same track) against the package in libcosim: skyhook 40 kN s/m lowers
    W_z at the centre by 11 % (2.001 → 1.786, measured), as examples/skyhook.py shows; the
    comfort index of libcosim's run equals the host's to 1e-9."""
    passive = simulate(fmu_path, duration_s=DURATION)
    wp = passive.sperling("carbody.acc_centre")
    wa = libcosim_run.sperling("carbody.acc_centre")
    assert wa == pytest.approx(host_active.sperling("carbody.acc_centre"), rel=1e-9)
    assert wa < 0.95 * wp, (wa, wp)


@pytest.mark.slow
def test_fmpy_ssp_master_runs_the_package_and_agrees_after_its_start(libcosim_run, package):
    """fmpy's simulate_ssp exchanges no values before the first step, so its carbody starts on
    a flat track and sees it appear at t_1: a start transient, decayed below 1e-9 of the signal
    by 15 s (measured 1.1e-10; 1.7e-13 after 20 s), after which it equals libcosim's run."""
    from fmu_carbody.system.run import run_fmpy_ssp

    fm = run_fmpy_ssp(package, outputs=RECORDED)
    assert (fm.loop, libcosim_run.loop) == ("fmpy", "libcosim")  # the master that ran
    late = slice(15000, None)
    for name in RECORDED:
        assert _rel(fm.outputs[name][late], libcosim_run.outputs[name][late]) <= 1e-9, name
    early = _rel(
        fm.outputs["carbody.acc_centre"][:1000], libcosim_run.outputs["carbody.acc_centre"][:1000]
    )
    assert early > 0.1  # the start transient is real, not a bug hidden by the tolerance
    with pytest.raises(ValueError, match="connectors only"):
        run_fmpy_ssp(package, outputs=["bogie1.acc"])


@pytest.fixture(scope="module")
def passive_package(fmu_cache, tmp_path_factory):
    out = tmp_path_factory.mktemp("passive") / "Passive.ssp"
    return write_ssp(out, controller=None, duration_s=15.0, cache_root=fmu_cache)


def test_passive_package_has_two_components(passive_package, fmu_path):
    path = passive_package
    run = read_ssp(path)
    assert run.controller is None
    with zipfile.ZipFile(path) as zf:
        assert "resources/SkyhookController.fmu" not in zf.namelist()
        validate_ssd(zf.read("SystemStructure.ssd"))
    from fmu_carbody.system.run import simulate_system

    host = simulate_system(path)
    ref = simulate(fmu_path, duration_s=15.0)
    for name in DEFAULT_OUTPUTS:
        assert _rel(host.outputs[name], ref.outputs[name]) <= 1e-12


@pytest.mark.slow
def test_libcosim_runs_the_passive_package_like_the_host(passive_package):
    platforms.libcosim()
    from fmu_carbody.system.run import run_libcosim, simulate_system

    lc, host = run_libcosim(passive_package), simulate_system(passive_package)
    np.testing.assert_array_equal(lc.forces, 0.0)  # no controller component
    for name in DEFAULT_OUTPUTS:
        assert _rel(lc.outputs[name], host.outputs[name]) <= 1e-9, name


# ------------------------------------------------------------------ a Python controller
def test_python_controller_package_structure(python_package):
    from fmpy.ssp.ssd import read_ssd

    from .system_controllers import SkyhookWithSecondaryDamping

    inputs = SkyhookWithSecondaryDamping.required_outputs
    run = read_ssp(python_package)
    assert isinstance(run.controller, PickledController)  # read, not loaded
    assert run.controller.names == ("tests.system_controllers.SkyhookWithSecondaryDamping",)
    assert run.host_controller(trust_python_controller=True) == SkyhookWithSecondaryDamping()
    assert run.controller_inputs == inputs
    assert run.fmus["controller"] == "resources/PythonController.fmu"
    with zipfile.ZipFile(python_package) as zf:
        assert "resources/SkyhookController.fmu" not in zf.namelist()
        validate_ssd(zf.read("SystemStructure.ssd"))
    ssd = read_ssd(str(python_package), validate=True)
    got = {
        (c.startElement, c.startConnector, c.endElement, c.endConnector)
        for c in ssd.system.connections
    }
    assert got == set(connections(inputs)) and len(got) == 8 + 4 + 2
    assert {("carbody", n, "controller", n) for n in inputs} <= got


@pytest.mark.slow
def test_libcosim_runs_a_python_controller_like_the_host(python_package):
    """libcosim runs the pythonfmu controller FMU; the host runs the same (unpickled) Python
    controller delayed one step: equal to 1e-9, as for the native Skyhook."""
    platforms.libcosim()
    from fmu_carbody.system.run import run_libcosim, simulate_system

    lc = run_libcosim(python_package, outputs=RECORDED, trust_python_controller=True)
    host = simulate_system(python_package, outputs=RECORDED, trust_python_controller=True)
    assert "SkyhookWithSecondaryDamping" in host.controller
    for name in RECORDED:
        assert _rel(lc.outputs[name], host.outputs[name]) <= 1e-9, name
    assert _rel(lc.forces[:-1], host.forces[:-1]) <= 1e-9
    assert np.abs(lc.forces).max() > 1e3  # the controller acts (2.7 kN at most, measured)
    # Without the delay the centre acceleration differs by 3.4e-3 (measured): not vacuous.
    undelayed = simulate_system(
        python_package, outputs=RECORDED, controller_delay_steps=0, trust_python_controller=True
    )
    assert _rel(lc.outputs["carbody.acc_centre"], undelayed.outputs["carbody.acc_centre"]) > 1e-3


@pytest.mark.slow
def test_reading_validating_and_describing_a_package_never_unpickle(python_package, tmp_path):
    """docs/design.md §9.3: a package is data until a run is told to trust it. Reading,
    validating, describing and repackaging it (the container FMU) leave its pickle alone;
    every run refuses it, saying why and how to opt in; nothing was written."""
    from fmu_carbody.system.container import build_container_fmu
    from fmu_carbody.system.run import run_fmpy_ssp, run_libcosim, simulate_system
    from fmu_carbody.system.ssp import UntrustedControllerError

    marker = tmp_path / "unpickled.txt"
    hostile = marking_package(python_package, tmp_path / "Hostile.ssp", str(marker))
    run = read_ssp(hostile)
    with zipfile.ZipFile(hostile) as zf:
        validate_ssd(zf.read("SystemStructure.ssd"))
    described = repr(run.controller)
    build_container_fmu(hostile, tmp_path / "Hostile.fmu")
    assert described == "pickled Python controller tests.system_controllers.leave_a_mark"
    refusal = (
        r"Hostile\.ssp: resources/PythonController\.fmu carries a pickled Python controller "
        r"\(it names tests\.system_controllers\.leave_a_mark\); running the package unpickles "
        r"and runs that Python code with your rights, so it runs only if you trust the package: "
        r"pass trust_python_controller=True \(CLI: .*--trust-controller\)"
    )
    runs = [run.host_controller, lambda: simulate_system(hostile), lambda: run_fmpy_ssp(hostile)]
    if importlib.util.find_spec("libcosimpy") is not None:
        runs.append(lambda: run_libcosim(hostile))
    for attempt in runs:
        with pytest.raises(UntrustedControllerError, match=refusal):
            attempt()
    assert not marker.exists()


@pytest.mark.slow
def test_a_trusted_python_controller_runs_as_before(python_package, fmu_path, tmp_path):
    """With the opt-in the pickle runs (the marker appears) and the host's run equals the run
    of the controller given to the host directly (the behaviour before the opt-in existed)."""
    from fmu_carbody.system.run import simulate_system

    from .system_controllers import SkyhookWithSecondaryDamping

    marker = tmp_path / "unpickled.txt"
    hostile = marking_package(python_package, tmp_path / "Hostile.ssp", str(marker))
    got = simulate_system(hostile, outputs=RECORDED, trust_python_controller=True)
    assert marker.read_text(encoding="utf-8") == "unpickled\n"
    info = read_ssp(python_package)
    direct = simulate(
        fmu_path,
        params=info.params,
        speed_kmh=info.speed_kmh,
        duration_s=info.duration_s,
        step_s=info.step_s,
        track=info.track(),
        controller=SkyhookWithSecondaryDamping(),
        outputs=[*RECORDED, "secondary.velocity[1]", "secondary.velocity[2]"],
        sensors=info.sensors,
        max_frequency_hz=info.max_frequency_hz,
        transient_s=info.transient_s,
        controller_delay_steps=1,
        progress=False,
    )
    for name in RECORDED:
        np.testing.assert_array_equal(got.outputs[name], direct.outputs[name])
    np.testing.assert_array_equal(got.forces, direct.forces)
    assert np.abs(got.forces).max() > 1e3


def test_an_unimportable_python_controller_is_named_when_it_is_loaded(python_package, tmp_path):
    """The pickle refers to its class by module and name: read_ssp names what it refers to
    without importing it; loading it where that module is not importable is a ValueError
    naming the entry."""
    bad = _edit_pickle(
        python_package,
        tmp_path / "bad.ssp",
        lambda body: body.replace(b"tests.system_controllers", b"tests.system_controllerz"),
    )
    run = read_ssp(bad)
    assert run.controller.names == ("tests.system_controllerz.SkyhookWithSecondaryDamping",)
    with pytest.raises(
        ValueError,
        match=r"PythonController\.fmu: resources/controller\.pickle: cannot unpickle the "
        r"controller here \(ModuleNotFoundError: .*tests\.system_controllerz",
    ):
        run.host_controller(trust_python_controller=True)
