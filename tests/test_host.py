"""The co-simulation host: comfort against the covariance method, controllers, measured
profiles, results on disk. FMU runs happen in child processes (see host_isolation)."""

import dataclasses
import json
import math
import os

import numpy as np
import pytest

from fmu_carbody import VehicleParameters, VerticalVehicle
from fmu_carbody.analysis import comfort, ride
from fmu_carbody.analysis.weightings import weighting
from fmu_carbody.atomic import atomic_write
from fmu_carbody.cosim import results as results_mod
from fmu_carbody.cosim.control import PassiveController, Skyhook
from fmu_carbody.cosim.host import DEFAULT_OUTPUTS, run_profile, simulate
from fmu_carbody.cosim.results import FILES
from fmu_carbody.model.discrete import DiscreteVehicle
from fmu_carbody.track import read_profile, write_profile

from .host_isolation import OneForceController, SineController, run_isolated, run_script
from .reference import lsim_states

SPEED = 200.0
CENTRE = "carbody.acc_centre"


@pytest.fixture(scope="module")
def fmu(fmu_path):
    # The default FMU (native, FMI 2.0), built once per session by conftest.py.
    return fmu_path


@pytest.fixture(scope="module")
def passive_300(fmu):
    return {seed: run_isolated(fmu_path=fmu, duration_s=300.0, seed=seed) for seed in (0, 1)}


@pytest.fixture(scope="module")
def short_run(fmu):
    return run_isolated(fmu_path=fmu, duration_s=20.0, seed=3)


# ---------------------------------------------------------------------- comfort vs covariance
@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("output", DEFAULT_OUTPUTS)
def test_time_domain_wz_matches_covariance(passive_300, seed, output):
    r = passive_300[seed]
    x = r.position(output)
    cov = float(ride.sperling(None, SPEED, [x], "german_high", method="covariance")[0])
    wz = r.sperling(output, "filter")
    assert r.sperling_covariance(output) == cov
    # The requirement.
    assert wz == pytest.approx(cov, rel=0.02)
    # Why it holds far more tightly: the synthesised track is periodic random with the period
    # of the comfort window, so a_w² over the window is the harmonic sum of B²|H|²S exactly (no
    # realisation scatter; a Gaussian record of 290 s would scatter by 0.15/√(B_e T) ≈ 1 % in
    # W_z at the centre, B_e ≈ 0.75 Hz). What remains is deterministic and each part is
    # ≤ 0.1 % in a_w, i.e. ≤ 0.03 % in W_z = 4.42 a_w^0.3: Tustin warping 2(πf h)²/3, the
    # piecewise-linear track sinc²(f h), the filter's start from rest (0.22 s of 290 s), the
    # e⁻⁵ residue of the start-up transient, and the 3.4e-4 rad/m harmonic spacing against the
    # ≥ 0.04 rad/m resonance widths. 0.3 % is three times their sum.
    assert wz == pytest.approx(cov, rel=3e-3)


@pytest.mark.slow
def test_other_speed_and_spectrum_match_covariance(fmu):
    # 300 km/h, German low-disturbance spectrum, a one-minute run (49.6 s window): the window
    # is still one track period, so the same deterministic budget applies; the harmonic
    # spacing 1.5e-3 rad/m still puts ~8 harmonics in the half-power width of carbody bounce.
    r = run_isolated(fmu_path=fmu, speed_kmh=300.0, duration_s=60.0, track="german_low")
    for output in DEFAULT_OUTPUTS:
        cov = ride.sperling(None, 300.0, [r.position(output)], "german_low", method="covariance")
        assert r.sperling(output) == pytest.approx(float(cov[0]), rel=3e-3)


@pytest.mark.slow
def test_band_method_is_reported_and_differs_from_filter(passive_300):
    r = passive_300[0]
    acc = r.outputs[CENTRE]
    k0 = math.ceil(r.transient_s / r.step_s - 1e-9)
    assert r.sperling(CENTRE, "band") == comfort.sperling_band(acc[k0:-1], 1 / r.step_s)
    # The filter runs from t = 0; only its output over [t_d, T) is rated (docs/design.md §4.2).
    weighted = weighting("sperling_z").filter(acc[:-1], 1 / r.step_s)[k0:]
    wz = comfort.sperling_from_rms(np.sqrt(np.mean(weighted**2)))
    assert r.sperling(CENTRE, "filter") == pytest.approx(wz, rel=1e-12)
    # Cubic norm of lines vs quadratic RMS: not the same number for a broadband response.
    assert abs(r.sperling(CENTRE, "band") / r.sperling(CENTRE, "filter") - 1) > 0.05


@pytest.mark.slow
def test_first_row_is_the_equilibrium_on_the_initial_track(fmu):
    """The host sets z_0, dz_0 before fmi2ExitInitializationMode: the FMU starts at rest in
    static equilibrium on the track under it, and row 0 shows that state with row 0's inputs.
    Hand-derived values: displacements K y = D_w z_0; with ẏ = 0 and K y = D_w z_0 the only
    force left is the primary dampers' c_p dz_0, so bogie 1 accelerates at c_p (dz_1 + dz_2)/m_t
    and the carbody not at all."""
    names = ("carbody.z", "bogie1.z", "bogie1.acc", "carbody.acc_centre")
    r = run_isolated(fmu_path=fmu, duration_s=2.0, outputs=names, seed=5)
    vehicle, p = VerticalVehicle(), VehicleParameters()
    z0, dz0 = r.inputs.z[0], r.inputs.chord_slope[0]
    y0 = np.linalg.solve(vehicle.K, vehicle.D_w @ z0)
    assert np.max(np.abs(z0)) > 1e-4  # the track is displaced at t = 0
    assert r.outputs["carbody.z"][0] == pytest.approx(y0[0], rel=1e-9)
    assert r.outputs["bogie1.z"][0] == pytest.approx(y0[2 + p.n_modes], rel=1e-9)
    acc = p.primary_damping * (dz0[0] + dz0[1]) / p.bogie_mass
    assert r.outputs["bogie1.acc"][0] == pytest.approx(acc, rel=1e-9)
    assert abs(r.outputs["carbody.acc_centre"][0]) < 1e-12


# ---------------------------------------------------------------------- controllers
@pytest.mark.slow
def test_zero_controller_gives_passive_result_exactly(fmu, short_run):
    zero = run_isolated(fmu_path=fmu, duration_s=20.0, seed=3, controller=PassiveController())
    for name in DEFAULT_OUTPUTS:
        np.testing.assert_array_equal(zero.outputs[name], short_run.outputs[name])
    np.testing.assert_array_equal(zero.forces, 0.0)
    assert zero.sperling(CENTRE) == short_run.sperling(CENTRE)


def _equilibrium(vehicle, z0):
    """Rest state on a track displaced by z0 [m] at the wheelsets: K y = D_w z0, ẏ = 0."""
    y = np.linalg.solve(vehicle.K, vehicle.D_w @ z0)
    return np.concatenate([y, np.zeros(vehicle.n_dof)])


def _lsim_reference(r, positions=None):
    """The run's carbody accelerations from scipy.signal.lsim of the continuous model: the
    linear interpolant of the host's track samples (first-order hold, exact for it), held
    forces, from rest in static equilibrium on z_0. Nothing here uses the FMU's step maps.
    Row k: the outputs at t_k with the inputs of the step just ended (row 0: z_0, dz_0, no
    force yet), as the host records them. Columns: centre and above the bogies, or
    ``positions`` [m]."""
    vehicle = VerticalVehicle(r.params)
    p = r.params
    positions = [p.carbody_length / 2, *p.bogie_positions] if positions is None else positions
    z, dz = r.inputs.z, r.inputs.chord_slope
    x = lsim_states(vehicle, r.time, z, r.forces[:-1], _equilibrium(vehicle, z[0]), refine=1)
    u = np.hstack([z, np.vstack([dz[:1], dz[:-1]]), np.vstack([[0.0, 0.0], r.forces[:-1]])])
    C, D = vehicle.carbody_acceleration(positions)
    return x @ C.T + u @ D.T


def _assert_matches(r, ref, names=DEFAULT_OUTPUTS):
    for i, name in enumerate(names):
        a = r.outputs[name]  # exact on both sides: rounding only, 1e-9 of the record
        np.testing.assert_allclose(a, ref[:, i], rtol=0, atol=1e-9 * np.max(np.abs(a)))


@pytest.mark.slow
def test_host_passes_track_values_and_chord_slopes_to_the_fmu(short_run):
    # The FMU integrates the piecewise-linear track through the host's samples exactly: its
    # outputs are the continuous model driven by that interpolant (lsim), to rounding.
    _assert_matches(short_run, _lsim_reference(short_run))
    w = short_run.inputs
    np.testing.assert_allclose(w.chord_slope[:-1], np.diff(w.z, axis=0) / 1e-3, rtol=1e-9)
    # Passing the instantaneous velocity instead is first order and visibly different.
    dv = DiscreteVehicle(VehicleParameters())
    _, y_vel = dv.simulate(short_run.step_s, w.z[:-1], w.velocity[:-1])
    a = short_run.outputs["carbody.acc_bogie1"]
    assert np.max(np.abs(a[1:] - y_vel[:, 1])) > 1e-5 * np.max(np.abs(a))


@pytest.mark.slow
def test_vehicle_parameters_reach_the_fmu(fmu):
    params = VehicleParameters(
        bending_frequencies=(7.0,), bending_damping_ratios=(0.015,), primary_damping=60e3
    )
    r = run_isolated(fmu_path=fmu, params=params, duration_s=5.0, step_s=2e-3, speed_kmh=250)
    assert r.params == params and r.time[1] == 2e-3
    y = _lsim_reference(r)
    _assert_matches(r, y)
    # The default vehicle's response differs: the comparison is sensitive to the parameters.
    y0 = _lsim_reference(dataclasses.replace(r, params=VehicleParameters()))
    assert np.max(np.abs(y0[:, 0] - y[:, 0])) > 1e-2 * np.max(np.abs(y[:, 0]))


@pytest.mark.slow
def test_controller_forces_are_applied_and_held_from_each_step(fmu, short_run):
    r = run_isolated(fmu_path=fmu, duration_s=20.0, seed=3, controller=SineController(2e3, 5.0))
    assert "carbody.vel_bogie1" in r.outputs  # required_outputs are recorded
    expected = 2e3 * np.sin(2 * np.pi * 5.0 * r.time[:-1])
    np.testing.assert_array_equal(r.forces[:-1, 0], expected)
    np.testing.assert_array_equal(r.forces[:-1, 1], -expected)
    # Each F_k acts over the step from t_k: the reference with the same held forces agrees to
    # rounding, while a one-step shift would err by ~2 kN·2π·5 Hz·1 ms / 36 t ≈ 2e-3 m/s².
    _assert_matches(r, _lsim_reference(r))
    # F₁ = −F₂ pitches the carbody: no effect at the centre (pitch node, Y₂(L/2) = 0).
    bogie1 = "carbody.acc_bogie1"
    assert np.max(np.abs(r.outputs[bogie1] - short_run.outputs[bogie1])) > 1e-2
    np.testing.assert_allclose(r.outputs[CENTRE], short_run.outputs[CENTRE], atol=1e-12)


@pytest.mark.slow
def test_skyhook_lowers_wz_at_the_centre(fmu, passive_300):
    sky = Skyhook(gain=40e3, force_limit=10e3)
    active = run_isolated(fmu_path=fmu, duration_s=300.0, seed=0, controller=sky)
    passive = passive_300[0]
    v1, v2 = active.outputs["carbody.vel_bogie1"], active.outputs["carbody.vel_bogie2"]
    # The law F_j = sat(−c_sky v_j) with v_j at t_k, held over the step from t_k.
    np.testing.assert_allclose(active.forces[:-1, 0], np.clip(-40e3 * v1[:-1], -1e4, 1e4))
    np.testing.assert_allclose(active.forces[:-1, 1], np.clip(-40e3 * v2[:-1], -1e4, 1e4))
    assert np.max(np.abs(active.forces)) <= 10e3
    # Same realisation (same seed, same profile): skyhook damps the carbody bounce that
    # dominates the centre. Both values are deterministic to ≤ 0.3 % (see above), so a 3 %
    # reduction is a real effect.
    assert active.sperling(CENTRE) < 0.97 * passive.sperling(CENTRE)
    np.testing.assert_array_equal(active.inputs.z, passive.inputs.z)


# ---------------------------------------------------------------------- measured profiles
@pytest.mark.slow
def test_measured_profile_equal_to_synthesised_gives_same_result(fmu, short_run, tmp_path):
    profile = run_profile(None, SPEED, 20.0, 1e-3, "german_high", seed=3)
    path = write_profile(profile, tmp_path / "track.csv")
    measured = run_isolated(fmu_path=fmu, duration_s=20.0, track=read_profile(path))
    assert measured.track == str(path) and measured.seed is None
    assert measured.sperling_covariance(CENTRE) is None
    # Same points; a not-a-knot spline instead of the Hermite one with the spectral slope:
    # the wheelset inputs agree to O((Ω Δs)⁴) ≈ 1e-5 of the shortest-wavelength content.
    np.testing.assert_allclose(
        measured.inputs.z, short_run.inputs.z, rtol=0, atol=1e-4 * np.std(short_run.inputs.z)
    )
    for name in DEFAULT_OUTPUTS:
        a, b = measured.outputs[name], short_run.outputs[name]
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-3 * np.std(b))
        assert measured.sperling(name) == pytest.approx(short_run.sperling(name), rel=1e-4)
        assert measured.sperling(name, "band") == pytest.approx(
            short_run.sperling(name, "band"), rel=1e-4
        )


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"speed_kmh": -10}, r"speed_kmh = -10"),
        ({"duration_s": 1.0005}, r"whole number of steps"),
        ({"duration_s": 0.0}, r"duration_s = 0\.0"),
        ({"step_s": float("nan")}, r"step_s = nan"),
        ({"controller": 3}, r"controller = 3: must be callable"),
        ({"outputs": ()}, r"at least one output"),
        (
            {
                "params": VehicleParameters(
                    bending_frequencies=(8,) * 5, bending_damping_ratios=(0.02,) * 5
                )
            },
            r"n_modes = 5: the FMU supports at most 4",
        ),
        ({"fmu_path": "/nonexistent/x.fmu"}, r"no such FMU file"),
        ({"backend": "java"}, r"backend = 'java': must be one of 'native'"),
        ({"backend": "python", "fmu_path": None, "duration_s": -1.0}, r"duration_s = -1.0"),
        ({"sensors": (0.0, 30.0, 1.0)}, r"sensors = \(0\.0, 30\.0, 1\.0\): give 3 positions"),
        ({"sensors": (0.0, 1.0)}, r"give 3 positions"),
    ],
)
def test_bad_arguments_raise_before_running(kwargs, message):
    with pytest.raises((ValueError, OSError), match=message):
        simulate(
            **{"duration_s": 1.0, "progress": False, "fmu_path": "/nonexistent/x.fmu", **kwargs}
        )


@pytest.mark.slow
def test_controller_returning_one_force_is_a_clear_error(fmu):
    with pytest.raises(
        RuntimeError, match=r"controller returned \(1\.0,\) at t = 0 s: must be two"
    ):
        run_isolated(fmu_path=fmu, duration_s=1.0, controller=OneForceController())


def test_the_fmu_must_be_of_the_backend_asked_for(native_fmu2, native_fmu3):
    with pytest.raises(ValueError, match=r"is a native FMU, not one of backend = 'python'"):
        simulate(native_fmu2, duration_s=1.0, progress=False, backend="python")
    with pytest.raises(ValueError, match=r"is a native FMU, not one of backend = 'python'"):
        simulate(native_fmu3, duration_s=1.0, progress=False, backend="python")
    # FMI 3.0 runs (docs/design.md §7.7): the same bits as the FMI 2.0 build of the same core.
    two, three = (simulate(f, duration_s=1.0, progress=False) for f in (native_fmu2, native_fmu3))
    assert np.array_equal(two.outputs["carbody.acc_centre"], three.outputs["carbody.acc_centre"])


@pytest.mark.slow
def test_both_backends_give_the_same_record(short_run, fmu_env):
    """backend="python" runs the pythonfmu reference FMU from the cache; its record equals the
    native product's to round-off (both integrate the same exact step, docs/design.md §6.2,
    §7.3)."""
    python = run_isolated(env=fmu_env, backend="python", duration_s=20.0, seed=3)
    assert python.fmu_path.endswith("CarbodyVertical_pythonfmu.fmu")
    assert short_run.fmu_path.endswith("/CarbodyVertical.fmu")
    for name in DEFAULT_OUTPUTS:
        a, b = short_run.outputs[name], python.outputs[name]
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * np.abs(b).max())
    np.testing.assert_array_equal(short_run.inputs.z, python.inputs.z)


def test_unknown_output_names_the_choices(fmu):
    with pytest.raises(ValueError, match=r"output 'carbody.acc_roof': not an output .*carbody"):
        simulate(fmu, duration_s=1.0, outputs=("carbody.acc_roof",), progress=False)


@pytest.mark.slow
def test_result_rejects_bad_comfort_requests(short_run):
    with pytest.raises(ValueError, match=r"method = 'peak'"):
        short_run.sperling(CENTRE, "peak")
    with pytest.raises(ValueError, match=r"output = 'bogie1.acc': not recorded"):
        short_run.sperling("bogie1.acc")
    with pytest.raises(ValueError, match=r"discard_s = 25"):
        short_run.sperling(CENTRE, discard_s=25)


# ---------------------------------------------------------------------- results on disk
@pytest.mark.slow
def test_save_writes_csv_json_and_plots(short_run, tmp_path):
    paths = short_run.save(tmp_path / "out")
    assert [p.name for p in paths.values()] == list(FILES)
    data = json.loads(paths["summary.json"].read_text())
    assert data["parameters"] == VehicleParameters().to_dict()
    assert (data["speed_kmh"], data["track"], data["seed"]) == (SPEED, "german_high", 3)
    rows = {row["output"]: row for row in data["comfort"]}
    assert set(rows) == set(DEFAULT_OUTPUTS)
    for name, row in rows.items():
        assert row["position_m"] == short_run.position(name)
        assert row["wz"]["filter"] == short_run.sperling(name, "filter")
        assert row["wz"]["band"] == short_run.sperling(name, "band")
        assert row["wz"]["covariance"] == short_run.sperling_covariance(name)
        assert row["rating"]["filter"] == comfort.rating(row["wz"]["filter"])
    assert data["methods"]["covariance"] == "covariance (analytic)"
    table = np.loadtxt(paths["timeseries.csv"], delimiter=",", skiprows=1)
    header = paths["timeseries.csv"].read_text().split("\n", 1)[0].split(",")
    # Every column carries its unit (the FMU's): accelerations, track z and dz, forces.
    assert header == [
        "time [s]",
        *(f"{name} [m/s2]" for name in DEFAULT_OUTPUTS),
        *(f"track.z[{j}] [m]" for j in range(1, 5)),
        *(f"track.dz[{j}] [m/s]" for j in range(1, 5)),
        "actuator.force[1] [N]",
        "actuator.force[2] [N]",
    ]
    assert table.shape == (short_run.time.size, 4 + 4 + 4 + 2)
    np.testing.assert_allclose(table[:, 0], short_run.time, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(table[:, 1], short_run.outputs[CENTRE], rtol=1e-9, atol=1e-15)
    for name in ("acceleration.png", "psd.png"):
        assert paths[name].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


@pytest.mark.slow
def test_interrupted_save_leaves_no_partial_file(short_run, tmp_path, monkeypatch):
    out = tmp_path / "out"

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(results_mod, "_plot_psd", interrupted)
    with pytest.raises(KeyboardInterrupt):
        short_run.save(out)
    # Files before the interruption are complete; none after it exists; no temporary is left.
    assert sorted(p.name for p in out.iterdir()) == ["acceleration.png", "timeseries.csv"]
    assert not (out / "summary.json").exists()
    rows = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    assert rows.shape[0] == short_run.time.size


@pytest.mark.slow
def test_interrupted_overwrite_keeps_the_previous_file(short_run, tmp_path, monkeypatch):
    out = tmp_path / "out"
    short_run.save(out)
    before = (out / "timeseries.csv").read_bytes()

    def half_then_interrupt(fh, data, **kwargs):
        fh.write("0.0,1.0\n" * 10)
        raise KeyboardInterrupt

    monkeypatch.setattr(results_mod.np, "savetxt", half_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        short_run.save(out)
    assert (out / "timeseries.csv").read_bytes() == before
    assert _leftovers(out) == []


@pytest.mark.slow
def test_interrupted_resave_unmarks_the_earlier_result(short_run, tmp_path, monkeypatch):
    out = tmp_path / "out"
    short_run.save(out)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    # Interrupted after the new timeseries.csv: the earlier summary.json must not stay next
    # to it, marking the folder as a complete result that it no longer is.
    monkeypatch.setattr(results_mod, "_plot_time", interrupted)
    with pytest.raises(KeyboardInterrupt):
        short_run.save(out)
    assert not (out / "summary.json").exists()
    assert (out / "timeseries.csv").exists() and _leftovers(out) == []
    monkeypatch.undo()
    short_run.save(out)  # and a complete save marks it again
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)


def test_unusable_output_folder_is_a_clear_error(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("keep")
    with pytest.raises(NotADirectoryError, match=f"output folder {str(afile)!r}: exists and is"):
        results_mod.prepare_output_dir(afile)
    assert afile.read_text() == "keep"
    with pytest.raises(OSError, match=f"output folder {str(afile / 'sub')!r}: cannot be created"):
        results_mod.prepare_output_dir(afile / "sub")
    if os.path.isdir("/proc/self"):  # Linux: a folder no one can create
        with pytest.raises(OSError, match="output folder '/proc/x': cannot be created"):
            results_mod.prepare_output_dir("/proc/x")
    made = results_mod.prepare_output_dir(tmp_path / "a" / "b")
    assert made.is_dir() and list(made.iterdir()) == []  # the write probe leaves nothing


def test_atomic_write_replaces_only_on_success(tmp_path):
    target = tmp_path / "f.txt"
    with atomic_write(target) as fh:
        fh.write("one")
    assert target.read_text() == "one"
    assert oct(target.stat().st_mode & 0o777) == oct(0o666 & ~_umask())
    with pytest.raises(RuntimeError), atomic_write(target) as fh:
        fh.write("two, half")
        raise RuntimeError("interrupted")
    assert target.read_text() == "one"
    assert _leftovers(tmp_path) == []
    with pytest.raises(ValueError, match="mode = 'a'"), atomic_write(target, "a"):
        pass


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


@pytest.mark.slow
def test_default_fmu_is_the_cached_native_one(fmu_env, native_fmu2):
    """Without fmu_path the host runs the package's native FMU from the cache (built once by
    the session into the same cache, so found, not rebuilt: tests/test_fmu_build.py builds
    into an empty one)."""
    env = fmu_env
    first = run_isolated(env=env, duration_s=2.0)
    assert first.fmu_path == str(native_fmu2)
    stamp = os.stat(first.fmu_path).st_mtime_ns
    second = run_isolated(env=env, duration_s=2.0)
    assert second.fmu_path == first.fmu_path
    assert os.stat(second.fmu_path).st_mtime_ns == stamp
    np.testing.assert_array_equal(second.outputs[CENTRE], first.outputs[CENTRE])


@pytest.mark.slow
def test_sensor_outputs_sit_at_their_positions(fmu):
    outputs = ("carbody.acc_centre", "sensor.acc[1]", "sensor.acc[2]", "sensor.acc[3]")
    r = run_isolated(fmu_path=fmu, duration_s=13.0, outputs=outputs, sensors=(0.0, 12.25, 24.5))
    assert r.sensors == (0.0, 12.25, 24.5)
    assert [r.position(n) for n in outputs] == [12.25, 0.0, 12.25, 24.5]
    a = r.outputs["carbody.acc_centre"]
    np.testing.assert_allclose(r.outputs["sensor.acc[2]"], a, rtol=0, atol=1e-12 * np.max(abs(a)))
    cov = ride.sperling(None, SPEED, [0.0, 24.5], method="covariance")
    got = [r.sperling_covariance(n) for n in ("sensor.acc[1]", "sensor.acc[3]")]
    assert got == pytest.approx(cov, rel=1e-8)  # one position at a time vs both together
    assert r.position("bogie1.acc") is None


@pytest.mark.slow
def test_default_sensors_follow_the_carbody_length(fmu):
    params = VehicleParameters(carbody_length=21.0, carbody_pitch_inertia=36_000 * 21.0**2 / 12)
    r = run_isolated(fmu_path=fmu, params=params, duration_s=13.0, outputs=("sensor.acc[3]",))
    assert r.sensors == (0.0, 10.5, 21.0)
    _assert_matches(r, _lsim_reference(r, [21.0]), ["sensor.acc[3]"])


_COUNT_EXPM = """
import sys
import scipy.linalg
calls = []
expm = scipy.linalg.expm
scipy.linalg.expm = lambda a, *p, **k: calls.append(a.shape) or expm(a, *p, **k)
from fmu_carbody.cosim.host import simulate
r = simulate(fmu_path=sys.argv[1], duration_s=200.0, progress=False)
print("steps", r.time.size - 1, "expm", len(calls))
from fmu_carbody.fmu.pythonfmu_workarounds import exit_skipping_native_teardown
exit_skipping_native_teardown(0)
"""


@pytest.mark.slow
def test_a_200_s_run_computes_one_matrix_exponential(pythonfmu_fmu, tmp_path):
    """The host passes one identical step size for a uniform run (docs/design.md §6.2): counted
    in the pythonfmu FMU, whose step maps come from scipy in the host's process."""
    proc = run_script(["-c", _COUNT_EXPM, str(pythonfmu_fmu)], tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.split() == ["steps", "200000", "expm", "1"]


@pytest.mark.slow
def test_transient_override_sets_window_and_track_period(fmu):
    """transient_s = 5 s: the window is [5 s, 20 s) and the synthesised track repeats with
    that window's length, so the track under wheelset 1 at t and t + 15 s is the same."""
    r = run_isolated(fmu_path=fmu, duration_s=20.0, seed=3, transient_s=5.0)
    assert r.transient_s == 5.0 and r.window() == slice(5000, 20000)
    z = r.inputs.z[:, 0]
    np.testing.assert_allclose(z[15_000:], z[:5001], rtol=0, atol=1e-6 * np.std(z))
    assert np.max(np.abs(z[14_000:19_001] - z[:5001])) > 0.1 * np.std(z)  # not any shift


# ---------------------------------------------------------------------- other standards
def test_fmu_equals_the_fast_discrete_model_of_the_statistics_tests(short_run):
    # tests/test_ride.py drives DiscreteVehicle.simulate_outputs with 30-minute records; here
    # it reproduces the FMU's own outputs for the same inputs, to rounding.
    # The FMU starts at rest in static equilibrium on the initial track (docs/design.md §6.8).
    v = VerticalVehicle(short_run.params)
    u0 = np.concatenate([short_run.inputs.z[0], np.zeros(6)])
    x0 = -np.linalg.solve(v.A, v.B @ u0)
    y = DiscreteVehicle(short_run.params).simulate_outputs(
        short_run.step_s, short_run.inputs.z[:-1], short_run.inputs.chord_slope[:-1], x0=x0
    )
    for i, name in enumerate(DEFAULT_OUTPUTS):
        a = short_run.outputs[name]
        np.testing.assert_allclose(a[1:], y[:, i], rtol=0, atol=1e-9 * np.max(np.abs(a)))


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_time_domain_iso_a_w_matches_the_analytic_value(passive_300, seed):
    # The 290 s window is one period of the periodic-random track: a_w² is the harmonic sum,
    # free of realisation scatter; the deterministic budget of the Sperling test (3e-3 in W_z,
    # i.e. ≤ 0.1 % per effect in a_w) applies to Wb as well, whose gain the Tustin filter warps
    # by ≤ 0.1 % below 20 Hz at 1 ms.
    r = passive_300[seed]
    for output in DEFAULT_OUTPUTS:
        rep = r.comfort(output)
        analytic = ride.weighted_acceleration_rms(
            None, SPEED, [r.position(output)], "german_high", weighting="Wb"
        )[0]
        assert rep.iso2631.a_w == pytest.approx(analytic, rel=3e-3)
        assert r.analytic_standards(output)["a_w_Wb_m_s2"] == pytest.approx(analytic, rel=1e-12)
        assert rep.sperling["filter"] == r.sperling(output)
        assert rep.sperling["band"] == r.sperling(output, "band")
        assert not rep.en12299.complete  # a 290 s window: no full 5 min section
        # Its 58 blocks against the analytic 60-block estimate: one section's P95 scatters by
        # ≈ 5 % (the SD of the 57th of 60 order statistics), so 20 % is four of those.
        assert rep.en12299.n_mv == pytest.approx(r.analytic_standards(output)["n_mv"], rel=0.2)


@pytest.mark.slow
def test_analytic_values_of_a_controlled_run_are_labelled_passive(short_run, tmp_path):
    """The analytic methods model the passive vehicle: next to a controlled run their value is
    the passive reference and the tables and summary say so (not a prediction of the run)."""
    import dataclasses

    controlled = dataclasses.replace(short_run, controller="Skyhook(gain=40000.0)")
    for result, passive in ((short_run, False), (controlled, True)):
        table = results_mod.format_comfort_table(result)
        assert ("covariance (analytic, passive)" in table) is passive
        assert "covariance (analytic)" in table or passive
        standards = results_mod.format_standards_table(result, "all").splitlines()
        heads = [line for line in standards if line.startswith("position")]
        assert len(heads) == 2
        assert all(("passive" in h) is passive and ("analytic" in h) is not passive for h in heads)
        data = json.loads(result.save(tmp_path / str(passive))["summary.json"].read_text())
        assert data["analytic_values_are_passive"] is passive
        assert data["methods"]["covariance"].endswith("passive)") is passive


@pytest.mark.slow
def test_standards_table_and_summary(short_run, tmp_path):
    text = results_mod.format_standards_table(short_run, "all")
    assert "EN 12299 mean comfort N_MV" in text and "ISO 2631-1 (Wb" in text
    assert "(EN 12299)" in text and "(ISO 2631-1)" in text
    assert "the standard asks 5 min" in text  # a 10 s window
    assert "EN 12299" not in results_mod.format_standards_table(short_run, "iso2631")
    with pytest.raises(ValueError, match="standard = 'sperling'"):
        results_mod.format_standards_table(short_run, "sperling")
    k0 = results_mod.analysis_start(short_run.transient_s, short_run.step_s)
    window = short_run.outputs[CENTRE][k0:-1]
    assert short_run.sperling(CENTRE, "band", segment_s=2.5) == comfort.sperling_band(
        window, 1 / short_run.step_s, 2.5
    )
    assert short_run.comfort(CENTRE, "sperling", segment_s=2.5).sperling["band"] == (
        short_run.sperling(CENTRE, "band", segment_s=2.5)
    )
    paths = short_run.save(tmp_path)
    data = json.loads(paths["summary.json"].read_text())
    entry = data["comfort_standards"][0]
    assert entry["output"] == DEFAULT_OUTPUTS[0]
    assert entry["iso2631"]["a_w_m_s2"] == short_run.comfort(DEFAULT_OUTPUTS[0]).iso2631.a_w
    assert set(entry["analytic"]) == {"a_w_Wb_m_s2", "n_mv"}


# ---------------------------------------------------------------------- the speed, checked once
BAD_SPEEDS = [-5.0, 0.0, float("nan"), float("inf"), True, "fast", None]


def _speed_error(bad) -> str:
    """What a bad ``speed_kmh`` must say: the value and the rule (docs/design.md §1.3)."""
    if isinstance(bad, bool):
        return f"speed_kmh = {bad!r}: must be a number (km/h), not a boolean"
    if not isinstance(bad, float):
        return f"speed_kmh = {bad!r}: must be a number (km/h)"
    return f"speed_kmh = {bad!r}: must be positive and finite (km/h)"


def _speed_entry_points():
    """Every public entry point on the host's path that takes ``speed_kmh``, called with it."""
    from fmu_carbody.cosim import host
    from fmu_carbody.track import profile as track_profile

    p = VehicleParameters()
    prof = run_profile(p, SPEED, 2.0, 1e-3, seed=0)
    t = np.arange(11) * 1e-3
    return {
        "simulate": lambda v: simulate("/nonexistent/x.fmu", p, v, 1.0, progress=False),
        "check_run": lambda v: host.check_run(p, v, 1.0, 1e-3),
        "profile_period": lambda v: host.profile_period(p, v, 1.0, 1e-3),
        "run_profile": lambda v: run_profile(p, v, 1.0, 1e-3),
        "WheelsetRun": lambda v: track_profile.WheelsetRun(p, v),
        "required_length": lambda v: track_profile.required_length(p, v, 1.0),
        "check_profile_length": lambda v: track_profile.check_profile_length(p, v, prof, 1.0),
        "wheelset_inputs": lambda v: track_profile.wheelset_inputs(p, v, prof, t),
        "resample_for_run": lambda v: track_profile.resample_for_run(prof, v, 1e-3),
        "wheelset_delays": lambda v: p.wheelset_delays(v),
    }


@pytest.mark.parametrize("bad", BAD_SPEEDS, ids=repr)
def test_a_bad_speed_is_the_same_clear_error_at_every_entry_point(bad):
    """The speed is checked once per public entry point, by one validator: each of them,
    whatever it does after, refuses a bad speed first with the error naming value and rule."""
    for name, call in _speed_entry_points().items():
        with pytest.raises(ValueError) as exc:
            call(bad)
        assert str(exc.value) == _speed_error(bad), name


@pytest.mark.parametrize("track", ["spectrum", "profile"])
def test_simulate_checks_the_speed_once(fmu, monkeypatch, track):
    """On simulate's path the speed is checked once, at its entry (issue 19 §2): the phases
    after it (profile synthesis, its period and length, the wheelset sampling) take the
    checked value. Counted over every module that calls the validator; the FMU sessions are
    replaced by no-ops (the run itself is not what is counted)."""
    import sys

    from fmu_carbody.cosim import host
    from fmu_carbody.model import parameters

    original = parameters.check_speed_kmh
    calls = []

    def counting(speed_kmh):
        calls.append(speed_kmh)
        return original(speed_kmh)

    for name, module in list(sys.modules.items()):
        if name.startswith("fmu_carbody") and getattr(module, "check_speed_kmh", None) is original:
            monkeypatch.setattr(module, "check_speed_kmh", counting)
    monkeypatch.setattr(host, "_native_session", lambda *args: None)
    monkeypatch.setattr(host, "_python_session", lambda *args: None)
    given = "german_high" if track == "spectrum" else run_profile(None, SPEED, 3.0, 1e-3, seed=2)
    calls.clear()
    result = simulate(fmu, speed_kmh=SPEED, duration_s=2.0, track=given, progress=False)
    assert calls == [SPEED]
    # The inputs are those of the public functions, each checking its own speed.
    expected = given if track == "profile" else run_profile(None, SPEED, 2.0, 1e-3, seed=0)
    from fmu_carbody.track import wheelset_inputs

    reference = wheelset_inputs(VehicleParameters(), SPEED, expected, result.time)
    np.testing.assert_array_equal(result.inputs.z, reference.z)
    np.testing.assert_array_equal(result.inputs.chord_slope, reference.chord_slope)
