"""The FMI system with a carbody description (issue 17 §3, docs/design.md §9.3): the SSP
package carries the carbody build of the native FMU, and libcosim, the project's host and an
independent lsim of the Python state space agree on its run.

Tolerances (measured on the shipped fe_carbody.toml, 12 modes up to 450 Hz and a tuned
transformer, 16 s at 1 ms with the Skyhook):

* host vs lsim: 1e-10 over the first 4 s, as tests/test_native_carbody.py (measured 5e-11),
  and 1e-9 over the whole run: lsim's own rounding grows with the 64 000 fine steps of 12
  lightly damped modes (its refine 1, 2 and 4 differ by 2e-10 by 2 s and 5e-10 by 15 s,
  measured), so past 4 s the reference, not the FMU, sets the tolerance (measured 6e-10).
* libcosim vs the host: 5e-9 (the beam package's is 1e-9, tests/test_system_ssp.py). The
  carbody FMU is exact for each step it is given, but libcosim passes step sizes from its
  nanosecond clock, t_{k+1} − t_k in doubles, that differ from the host's h by up to ulp(t_k)
  (≈ 1e-13 of h at t = 1 s) and vary from step to step; a change of h by one ulp (2e-16 of h)
  alone moves these outputs by 1.7e-11 over 15 s, against 2.5e-14 for the beam (the
  description's lightly damped high modes make the discretisation far more sensitive to h).
  Measured 1.3e-9, against 2.2e-11 of the host at 1 s and 4e-10 of libcosim to the lsim.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmu_carbody import VehicleParameters, VerticalVehicle
from fmu_carbody.carbody import load_carbody, write_carbody_toml
from fmu_carbody.fmu.interface import output_maps
from fmu_carbody.fmu.native.carbody import carbody_resource, read_carbody_resource
from fmu_carbody.model.fe_beam import beam_carbody
from fmu_carbody.system.ssp import RECORDED, read_ssp, write_ssp

from . import platforms
from .reference import lsim_states
from .ssp_edits import edited

ROOT = Path(__file__).resolve().parent.parent
TOML = ROOT / "examples" / "data" / "fe_carbody.toml"
DURATION = 16.0  # the carbody's transient (12.4 s), then a comfort window of one period


def _rel(a, b):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(np.asarray(b)).max())


@pytest.fixture(scope="module")
def carbody():
    return load_carbody(TOML)


@pytest.fixture(scope="module")
def package(carbody, fmu_cache, tmp_path_factory):
    """``fmu-carbody system --carbody fe_carbody.toml`` (Skyhook), through the CLI."""
    from fmu_carbody.cli import main

    out = tmp_path_factory.mktemp("ssp_carbody") / "Carbody.ssp"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FMU_CARBODY_CACHE", str(fmu_cache))
        argv = ["system", "--carbody", str(TOML), "--out", str(out), "--no-container"]
        assert main([*argv, "--duration", str(DURATION)]) == 0
    return out


@pytest.fixture(scope="module")
def host(package):
    from fmu_carbody.system.run import simulate_system

    return simulate_system(package, outputs=RECORDED)


@pytest.mark.slow
def test_package_carries_the_carbody_build_and_reads_back_its_vehicle(package, carbody):
    with zipfile.ZipFile(package) as zf, zf.open("resources/CarbodyVertical.fmu") as f:
        with zipfile.ZipFile(f) as fmu:
            assert fmu.read("resources/carbody.bin") == carbody_resource(carbody)
    run = read_ssp(package)
    got = run.params.carbody
    assert carbody_resource(got) == carbody_resource(carbody)  # every physical value, bit for bit
    assert run.params == VehicleParameters().with_carbody(got)
    assert run.params.bogie_positions == carbody.suspension_positions == (3.5, 21.0)
    assert run.sensors == (0.0, carbody.length / 2.0, carbody.length)


@pytest.mark.slow
def test_host_run_of_the_package_equals_lsim_of_the_python_state_space(host, package):
    """The carbody outputs of the package's host run equal an lsim of the Python state space
    of the carbody read back from the package, driven by the run's own track and forces."""
    run = read_ssp(package)
    vehicle = VerticalVehicle(run.params)
    maps = {o.name: o for o in output_maps(vehicle, run.sensors)}
    C = np.vstack([maps[n].C for n in RECORDED])
    D = np.vstack([maps[n].D for n in RECORDED])
    t, z, F = host.time, host.inputs.z, host.forces[:-1]
    slope = np.diff(z, axis=0) / np.diff(t)[:, None]
    # The start: static equilibrium on the track, x = −A⁻¹ B u with the rates zeroed (§6.8).
    u0 = np.concatenate([z[0], np.zeros(6)])
    x0 = -np.linalg.solve(vehicle.A, vehicle.B @ u0)
    x = lsim_states(vehicle, t, z, F, x0, refine=4)
    ref = x[1:] @ C.T + np.hstack([z[1:], slope, F]) @ D.T
    early = slice(0, 4000)  # 4 s: within lsim's own rounding (module docstring)
    for j, name in enumerate(RECORDED):
        assert _rel(host.outputs[name][1:][early], ref[early, j]) <= 1e-10, name
        assert _rel(host.outputs[name][1:], ref[:, j]) <= 1e-9, name
    assert np.abs(F).max() > 100.0  # the Skyhook acted


@pytest.mark.slow
def test_libcosim_runs_the_carbody_package_like_the_host(package, host, fmu_cache):
    platforms.libcosim()
    from fmu_carbody.system.run import run_libcosim

    lc = run_libcosim(package, outputs=RECORDED)
    for name in RECORDED:
        assert _rel(lc.outputs[name], host.outputs[name]) <= 5e-9, name
    assert _rel(lc.forces[:-1], host.forces[:-1]) <= 5e-9
    # The carbody matters: the beam's package gives another ride on the same track.
    beam = write_ssp(package.with_name("Beam.ssp"), duration_s=DURATION, cache_root=fmu_cache)
    from fmu_carbody.system.run import simulate_system

    other = simulate_system(beam, outputs=RECORDED)
    assert _rel(other.outputs["carbody.acc_centre"], host.outputs["carbody.acc_centre"]) > 0.05


def test_resource_round_trip_and_its_errors(carbody):
    data = carbody_resource(carbody)
    back = read_carbody_resource(data, "x.fmu: resources/carbody.bin")
    assert carbody_resource(back) == data and back.name == "x.fmu: resources/carbody.bin"
    beam = carbody_resource(carbody.with_equipment(()).tabulated(np.linspace(0, 24.5, 9)))
    assert carbody_resource(read_carbody_resource(beam)) == beam
    with pytest.raises(ValueError, match="no CVCARBD1 header"):
        read_carbody_resource(b"PK" + data[2:], "w")
    with pytest.raises(ValueError, match="checksum"):
        read_carbody_resource(data[:-9] + bytes([data[-9] ^ 1]) + data[-8:], "w")
    with pytest.raises(ValueError, match="bytes; its counts need"):
        read_carbody_resource(data[:-16] + data[-8:], "w")


def test_system_refuses_a_carbody_beyond_the_fmu_before_writing(tmp_path, capsys):
    """A carbody of 13 modes: the native FMU takes 12; nothing is written, nothing built."""
    from fmu_carbody.cli import main

    cb = beam_carbody(
        24.5, 1.9e9, 1400.0, n_modes=13, suspension_positions=(3.5, 21.0), name="thirteen"
    )
    toml = tmp_path / "thirteen.toml"
    write_carbody_toml(toml, cb)
    out = tmp_path / "out" / "P.ssp"
    assert main(["system", "--carbody", str(toml), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "carbody 'thirteen': 13 flexible modes; the native FMU takes at most 12" in err
    assert not out.parent.exists()
    with pytest.raises(ValueError, match=r"13 flexible modes; the native FMU takes at most 12"):
        write_ssp(out, params=VehicleParameters().with_carbody(cb))
    assert not out.parent.exists()


@pytest.mark.slow
def test_a_carbody_package_refuses_ssv_values_of_its_description(package, tmp_path):
    extra = b'<ssv:Parameter name="carbody.mass"><ssv:Real value="40000.0"/></ssv:Parameter>'

    def add_mass(ssv: bytes) -> bytes:
        return ssv.replace(b"</ssv:Parameters>", extra + b"</ssv:Parameters>", 1)

    bad = edited(package, tmp_path / "bad.ssp", edit={"resources/carbody.ssv": add_mass})
    with pytest.raises(ValueError, match=r"carbody\.ssv: carbody\.mass = 40000\.0: .*calculated"):
        read_ssp(bad)


def test_simulate_system_refuses_a_carbody_option(tmp_path, capsys):
    """The package's carbody FMU carries its carbody: a --carbody beside --system is refused
    (it was ignored), before the package is read."""
    from fmu_carbody.cli import main

    argv = ["simulate", "--system", str(tmp_path / "P.ssp"), "--carbody", str(TOML)]
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    assert "--carbody: the package" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_container_of_the_carbody_package_equals_the_host(package, host, tmp_path):
    """The container FMU of the package (docs/design.md §9.5) carries the carbody build and
    runs it as the host runs the package, to 1e-12: the carbody outputs taken back to the
    left limits of the slope and force jumps with D of the carbody's own output maps (as
    tests/test_system_container.py), and the forces. fmpy steps the container by h itself, as
    the host does; libcosim's steps differ in the last bits, and the container differs from
    its run by what the host does (module docstring)."""
    from fmpy import read_model_description, simulate_fmu

    from fmu_carbody.system.container import build_container_fmu
    from fmu_carbody.system.run import simulate_system

    container = build_container_fmu(package, tmp_path / "Carbody.fmu")
    names = ["carbody.acc_centre", "sensor.acc[1]", "bogie1.acc", "carbody.z", "flex.q[1]"]
    declared = {v.name: v for v in read_model_description(str(container)).modelVariables}
    assert set(names) <= set(declared) and "carbody.mass" not in declared  # calculated there
    got = simulate_fmu(
        str(container),
        stop_time=DURATION,
        step_size=1e-3,
        output_interval=1e-3,
        output=[*names, "actuator.force[1]"],
    )
    ref = simulate_system(package, outputs=names)
    run = read_ssp(package)
    maps = {o.name: o for o in output_maps(VerticalVehicle(run.params), run.sensors)}
    u = np.hstack([ref.inputs.z, ref.inputs.chord_slope, ref.forces])
    jump = np.zeros_like(u)
    jump[1:, 4:] = u[1:, 4:] - u[:-1, 4:]  # the slope and the forces jump; z does not
    # Not the last row: the host repeats its last slope and forces there (no step follows).
    for name in names:
        left = got[name] - jump @ maps[name].D
        assert _rel(left[:-1], ref.outputs[name][:-1]) <= 1e-12, name
    assert _rel(got["actuator.force[1]"][:-1], ref.forces[:-1, 0]) <= 1e-12


@pytest.mark.slow
def test_fmpy_ssp_master_runs_the_carbody_package_and_agrees_after_its_start(package, host):
    """fmpy's simulate_ssp starts the carbody on a flat track (docs/design.md §9.3): a start
    transient that decays like the slowest mode, e^(−t/τ) with τ ≈ 0.7 s here (measured 6e-7
    of the signal at 10 s, 4e-9 at 14 s), after which the run equals the host's."""
    from fmu_carbody.system.run import run_fmpy_ssp

    fm = run_fmpy_ssp(package, outputs=RECORDED)

    def rel(name, start):  # from sample `start` on, of the largest value of the whole run
        a, b = fm.outputs[name], host.outputs[name]
        return float(np.abs(a[start:] - b[start:]).max() / np.abs(b).max())

    for name in RECORDED:
        assert rel(name, 14000) <= 1e-8, name
        assert rel(name, 10000) > 30 * rel(name, 14000), name  # it decays: a transient
    assert rel("carbody.acc_centre", 0) > 0.1  # the start transient is real
