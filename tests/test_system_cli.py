"""``fmu-carbody system``, ``fmu-carbody simulate --system`` and ``fmu-carbody build --model``
(docs/design.md §9): the package and its FMUs from the command line, and clear errors."""

from __future__ import annotations

import re
import zipfile

import numpy as np
import pytest

from fmu_carbody.cli import main
from fmu_carbody.system.ssp import read_ssp, validate_ssd

from .ssp_edits import edited as _edited
from .ssp_edits import half as _half
from .ssp_edits import set_parameter as _set


@pytest.fixture
def cache(fmu_cache, monkeypatch):
    monkeypatch.setenv("FMU_CARBODY_CACHE", str(fmu_cache))


@pytest.mark.slow
def test_system_writes_package_container_and_wiring(cache, tmp_path, capsys):
    out = tmp_path / "dist" / "Ride.ssp"
    args = ["system", "--controller", "skyhook", "--gain", "30e3", "--duration", "15"]
    assert main([*args, "--out", str(out), "--fmus"]) == 0
    text = capsys.readouterr().out
    assert f"wrote {out}" in text and "container FMU" in text
    assert "controller: actuator.force[1]" in text and "carbody: actuator.force[1]" in text
    names = {p.name for p in out.parent.iterdir()}
    assert names == {
        "Ride.ssp",
        "Ride.fmu",
        "TrackIrregularity.fmu",
        "CarbodyVertical.fmu",
        "SkyhookController.fmu",
    }
    with zipfile.ZipFile(out) as zf:
        validate_ssd(zf.read("SystemStructure.ssd"))
    run = read_ssp(out)
    assert run.controller.gain == 30e3 and run.duration_s == 15.0


@pytest.mark.slow
def test_simulate_system_reports_the_comfort_indices(cache, system_package, tmp_path, capsys):
    assert main(["simulate", "--system", str(system_package), "--out", str(tmp_path / "r")]) == 0
    text = capsys.readouterr().out
    assert "Sperling ride index W_z" in text and "delayed 1 step(s)" in text
    assert "Loop: native" in text  # a package of native FMUs runs in the native loop (§7.7)
    assert (tmp_path / "r" / "summary.json").is_file()
    # The package's skyhook (40 kN s/m, unsaturated) closes the loop of the reference model:
    # its W_z at the centre within the perception filter's start-up allowance over the 19.6 s
    # window (tests/test_examples.py) and the printed rounding.
    from .reference import (
        CROSS_CHECK_SPEED_KMH,
        DESIGN_PARAMETERS,
        ROUNDING,
        design_bending,
        reference_wz,
        skyhook_damping,
        time_domain_tolerance,
    )

    par, bending = DESIGN_PARAMETERS, design_bending()
    sky = skyhook_damping(par, bending, 40e3)
    expected = float(
        reference_wz(par, bending, CROSS_CHECK_SPEED_KMH, [12.25], extra_damping=sky)[0]
    )
    centre = next(line for line in text.splitlines() if line.startswith("centre"))
    printed = float(re.search(r"filter \(RMS, time domain\)\s+(\d+\.\d+)", centre).group(1))
    assert printed == pytest.approx(expected, abs=ROUNDING + time_domain_tolerance(expected, 30.0))


def test_simulate_system_refuses_run_options(system_package, tmp_path, capsys):
    argv = ["simulate", "--system", str(system_package), "--out", str(tmp_path), "--speed", "100"]
    assert main(argv) == 2
    assert "--speed: the package" in capsys.readouterr().err


def test_simulate_system_refuses_a_bad_run_value_naming_the_file(system_package, tmp_path, capsys):
    edit = {"resources/track.ssv": _set("vehicle.speed", b'Real value="-200"')}
    bad = _edited(system_package, tmp_path / "bad.ssp", edit=edit)
    assert main(["simulate", "--system", str(bad), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "resources/track.ssv: vehicle.speed = -200.0: must be a positive" in err, err
    assert err.count("\n") == 1 and not (tmp_path / "r").exists()


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ("SystemStructure.ssd", "SystemStructure.ssd is not well-formed XML"),
        ("resources/track.ssv", "resources/track.ssv: not well-formed XML"),
        ("resources/CarbodyVertical.fmu", "resources/CarbodyVertical.fmu: the carbody component"),
    ],
)
def test_simulate_system_refuses_a_damaged_package_in_one_line(
    system_package, tmp_path, capsys, entry, message
):
    bad = _edited(system_package, tmp_path / "bad.ssp", edit={entry: _half})
    assert main(["simulate", "--system", str(bad), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--out", "x.zip"], "the package is an .ssp file"),
        (["--controller", "none", "--gain", "1"], "--gain 1: sets the skyhook controller"),
        (["--speed", "-5"], "speed_kmh = -5"),
        (["--profile-units", "mm"], "--profile-units: given without --profile"),
    ],
)
def test_system_errors_are_one_line(tmp_path, capsys, argv, message):
    assert main(["system", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err


@pytest.mark.slow
def test_build_model_track_with_a_profile_and_skyhook(cache, tmp_path, capsys, monkeypatch):
    from fmu_carbody.fmu.native import package

    real = package.build
    monkeypatch.setattr(
        package,
        "build",
        lambda spec, out, v=2, *, platform_names=None: real(
            spec, out, v, platform_names=platform_names or ["linux64"]
        ),
    )
    csv = tmp_path / "p.csv"
    s = np.arange(200) * 0.5
    csv.write_text("distance_m,z_mm\n" + "".join(f"{a},{np.sin(a)}\n" for a in s))
    assert main(["build", "--model", "track", "--profile", str(csv), "--out", str(tmp_path)]) == 0
    with zipfile.ZipFile(tmp_path / "TrackIrregularity.fmu") as zf:
        assert "resources/profile.bin" in zf.namelist()
    assert main(["build", "--model", "skyhook", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "SkyhookController.fmu").is_file()
    assert main(["build", "--model", "skyhook", "--profile", str(csv)]) == 2
    assert main(["build", "--model", "track", "--backend", "python"]) == 2
    err = capsys.readouterr().err
    assert "give it with --model track" in err and "native only" in err


CONTROLLERS = "tests.system_controllers"


@pytest.mark.slow
def test_system_packages_a_python_controller_and_simulate_runs_it(cache, tmp_path, capsys):
    """--controller MODULE:CLASS: the class made with no arguments, exported as
    PythonController.fmu, wired from the carbody outputs it reads; the container FMU runs it
    in FMPy, simulate --system runs the same controller in the host."""
    import fmpy

    from .system_controllers import SkyhookWithSecondaryDamping

    out = tmp_path / "Py.ssp"
    spec = f"{CONTROLLERS}:SkyhookWithSecondaryDamping"
    assert main(["system", "--controller", spec, "--duration", "15", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "carbody: secondary.velocity[2]" in text and "controller: secondary.velocity[2]" in text
    assert "controller: actuator.force[1]" in text
    run = read_ssp(out)
    assert run.host_controller(trust_python_controller=True) == SkyhookWithSecondaryDamping()
    assert run.controller_inputs == SkyhookWithSecondaryDamping.required_outputs
    rows = fmpy.simulate_fmu(
        str(out.with_suffix(".fmu")),
        stop_time=0.5,
        step_size=1e-3,
        output_interval=1e-3,
        output=["actuator.force[1]"],
    )
    assert np.abs(rows["actuator.force[1]"]).max() > 0.0  # the Python controller acts
    argv = ["simulate", "--system", str(out), "--out", str(tmp_path / "r"), "--trust-controller"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "SkyhookWithSecondaryDamping(gain=30000.0" in text and "Sperling ride index" in text


@pytest.mark.slow
def test_simulate_system_runs_a_pickled_controller_only_when_trusted(
    cache, python_package, tmp_path, capsys
):
    """docs/design.md §9.3: without --trust-controller the package is refused in one line,
    saying why and how to opt in, before the output folder; its pickle has not run."""
    from .ssp_edits import marking_package

    marker = tmp_path / "unpickled.txt"
    hostile = marking_package(python_package, tmp_path / "Hostile.ssp", str(marker))
    out = tmp_path / "r"
    assert main(["simulate", "--system", str(hostile), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "carries a pickled Python controller (it names tests.system_controllers." in err
    assert "with your rights" in err and "--trust-controller" in err
    assert not marker.exists() and not out.exists()
    argv = ["simulate", "--system", str(hostile), "--out", str(out), "--trust-controller"]
    assert main(argv) == 0
    assert marker.is_file() and (out / "summary.json").is_file()
    text = capsys.readouterr().out
    assert "pickled Python controller tests.system_controllers.leave_a_mark" in text
    # The flag belongs to --system.
    assert main(["simulate", "--out", str(tmp_path / "s"), "--trust-controller"]) == 2
    assert "--trust-controller: applies to running a package" in capsys.readouterr().err


def test_controller_module_attribute_is_an_instance_class_or_factory():
    from fmu_carbody.cli.system import load_controller

    from .system_controllers import INSTANCE, SkyhookWithSecondaryDamping

    assert load_controller(f"{CONTROLLERS}:INSTANCE") is INSTANCE
    assert load_controller(f"{CONTROLLERS}:default_controller").gain == 25e3
    made = load_controller(f"{CONTROLLERS}:SkyhookWithSecondaryDamping")
    assert made == SkyhookWithSecondaryDamping()


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        # Skyhook's gain has no default: the class cannot be made with no arguments.
        (
            "fmu_carbody.cosim.control:Skyhook",
            "Skyhook() with no arguments failed (TypeError: ",
        ),
        ("nosuch_module_xyz:Ctrl", "cannot import nosuch_module_xyz"),
        (f"{CONTROLLERS}:Missing", f"{CONTROLLERS} has no attribute Missing"),
        ("pid", "give skyhook, none or MODULE:ATTRIBUTE"),
        ("math:pi", "3.14159"),
    ],
)
def test_system_controller_errors_are_one_line(tmp_path, capsys, spec, message):
    assert main(["system", "--controller", spec, "--out", str(tmp_path / "a.ssp")]) == 2
    err = capsys.readouterr().err
    assert f"--controller {spec}: " in err and message in err and err.count("\n") == 1, err
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_build_and_package_a_designed_controller(cache, tmp_path, capsys):
    """``build --model controller --design ctrl.json`` writes LinearController.fmu (FMI 2 and
    3) carrying the file; ``system --controller linear --design ctrl.json`` packages it as the
    controller component, wired from the controller's inputs, with the container FMU."""
    from .system_controllers import LINEAR_INPUTS, linear_controller

    design = linear_controller().save(tmp_path / "ctrl.json")
    for fmi, name in ((2, "LinearController.fmu"), (3, "LinearController_fmi3.fmu")):
        args = ["build", "--model", "controller", "--design", str(design), "--fmi", str(fmi)]
        assert main([*args, "--out", str(tmp_path / "dist")]) == 0
        with zipfile.ZipFile(tmp_path / "dist" / name) as zf:
            assert zf.read("resources/ctrl.json") == design.read_bytes()
    out = tmp_path / "pkg" / "Linear.ssp"
    args = ["system", "--controller", "linear", "--design", str(design), "--duration", "15"]
    assert main([*args, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "container FMU" in text and "carbody: sensor.acc[1]" in text
    run = read_ssp(out)
    assert run.controller_inputs == LINEAR_INPUTS and run.controller.A.shape == (3, 3)
    assert (out.parent / "Linear.fmu").is_file()


@pytest.mark.parametrize(
    "args, message",
    [
        (["system", "--controller", "lqg"], "--controller lqg: needs --design ctrl.json"),
        (["system", "--controller", "lqg", "--design", "{d}"], "holds the 'random' controller"),
        (["system", "--controller", "skyhook", "--design", "{d}"], "with --controller lqg|"),
        (["system", "--controller", "linear", "--design", "{d}", "--step", "2e-3"], "at 0.001 s"),
        (["build", "--model", "controller"], "--model controller: needs --design"),
        (["build", "--model", "track", "--design", "{d}"], "--design {d}: the controller file"),
    ],
)
def test_designed_controller_options_are_checked(cache, tmp_path, capsys, args, message):
    """Each wrong combination exits 2 with a message naming the option and the rule, before
    anything is built."""
    from .system_controllers import linear_controller

    design = str(linear_controller().save(tmp_path / "ctrl.json"))
    args = [a.replace("{d}", design) for a in args]
    assert main([*args, "--out", str(tmp_path / "o.ssp")]) == 2
    assert message.replace("{d}", design) in capsys.readouterr().err
