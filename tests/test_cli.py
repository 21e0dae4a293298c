import zipfile
from pathlib import Path

import pytest

from fmu_carbody import VehicleParameters
from fmu_carbody.cli import build_main, main, modes


def test_modes_default(capsys):
    assert main(["modes"]) == 0
    out = capsys.readouterr().out
    assert "carbody bounce" in out and "1st bending" in out


def test_modes_from_file(tmp_path, capsys):
    path = tmp_path / "rigid.toml"
    VehicleParameters(bending_frequencies=(), bending_damping_ratios=()).to_toml(path)
    assert main(["modes", "--params", str(path)]) == 0
    out = capsys.readouterr().out
    assert "bending" not in out.split("mode  ")[-1]


def test_modes_bad_file(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("carbody_mass = -1\n")
    assert main(["modes", "--params", str(path)]) == 2
    assert "carbody_mass = -1.0: must be positive" in capsys.readouterr().err


@pytest.mark.parametrize(
    "exc, code, message",
    [
        (KeyboardInterrupt(), 130, "fmu-carbody modes: interrupted"),
        (
            RuntimeError("fmi2DoStep returned fmi2Error at t = 1 s (step 1000)"),
            2,
            "fmu-carbody modes: error: fmi2DoStep returned fmi2Error at t = 1 s (step 1000)",
        ),
        (zipfile.BadZipFile("File is not a zip file"), 2, "fmu-carbody modes: error: File is not"),
    ],
)
def test_interruptions_and_errors_are_one_line_not_a_traceback(
    monkeypatch, capsys, exc, code, message
):
    def failing(params):
        raise exc

    monkeypatch.setattr(modes, "VerticalVehicle", failing)
    assert main(["modes"]) == code
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1


def test_negative_numbers_reach_their_check(capsys):
    # argparse alone would take "-1e2" for an option ("expected one argument").
    assert main(["ride", "--speed", "-1e2"]) == 2
    assert "error: speed_kmh = -100.0: must be positive" in capsys.readouterr().err


def test_build_script_has_its_own_name(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        build_main(["--help"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.startswith("usage: build_fmu.py [-h] [--out DIR]")
    afile = tmp_path / "afile"
    afile.write_text("")
    assert build_main(["--out", str(afile)]) == 2
    assert capsys.readouterr().err.startswith(f"build_fmu.py: error: out_dir = {str(afile)!r}")


def test_transient_option_sets_the_shortest_duration(tmp_path, capsys):
    out = str(tmp_path / "o")
    assert main(["simulate", "--transient", "3", "--duration", "4", "--out", out]) == 2
    assert "--duration 4: must be at least 5.0 s" in capsys.readouterr().err
    assert main(["simulate", "--transient", "-1", "--out", out, "--fmu", "x.fmu"]) == 2
    assert "transient_s = -1.0: must be finite and ≥ 0" in capsys.readouterr().err


def test_params_takes_a_vehicle_name(capsys):
    # --params NAME_OR_FILE: the calibrated set's softer secondary gives a carbody bounce of
    # 0.594 Hz (0.716 Hz with the defaults).
    assert main(["modes", "--params", "zhou2009_calibrated"]) == 0
    out = capsys.readouterr().out
    assert "Vehicle parameters: zhou2009_calibrated" in out
    assert "k_s = 280000 N/m" in out
    bounce = next(x for x in out.splitlines() if x.startswith("carbody bounce"))
    assert bounce.split()[2] == "0.594"
    assert main(["ride", "--speed", "200", "--params", "zhou2009_reconstructed"]) == 0
    assert "2.455" in capsys.readouterr().out  # the defaults' front end


def test_params_unknown_name_lists_the_names(capsys):
    assert main(["modes", "--params", "zhou2010"]) == 2
    err = capsys.readouterr().err
    assert "'zhou2010': neither a named vehicle (zhou2009_calibrated" in err
    assert err.count("\n") == 1


@pytest.mark.slow
def test_ride_reports_every_standard(capsys):
    assert main(["ride", "--speed", "250", "--standard", "all", "--positions", "12.25"]) == 0
    out = capsys.readouterr().out
    assert "Sperling index W_z" in out and "(GB 5599)" in out
    assert "ISO 2631 weighted RMS a_w" in out and "(ISO 2631-1)" in out
    assert "EN 12299 mean comfort N_MV" in out and "(EN 12299)" in out
    from fmu_carbody.analysis import ride

    n_mv = ride.mean_comfort(None, 250.0, [12.25])[0]
    a_w = ride.weighted_acceleration_rms(None, 250.0, [12.25], weighting="Wb")[0]
    assert f"{n_mv:7.3f}" in out and f"{a_w:9.4f}" in out
    assert main(["ride", "--speed", "250", "--standard", "en12299", "--track", "fra_class5"]) == 0
    out = capsys.readouterr().out
    assert "track fra_class5" in out and "Sperling" not in out


@pytest.mark.slow
def test_weightings_prints_definitions_and_plots(tmp_path, capsys):
    png = tmp_path / "w.png"
    assert main(["weightings", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    for name in ("Wk", "Wd", "Wc", "Wb", "Wb_en12299", "sperling_z"):
        assert f"{name}: " in out
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_output_paths_are_checked_before_the_work(tmp_path, capsys):
    """A plot or results path that cannot be written is named (not a temporary file) and
    refused before anything is printed or computed."""
    missing = tmp_path / "no" / "w.png"
    assert main(["weightings", "--plot", str(missing)]) == 2
    captured = capsys.readouterr()
    assert f"{missing}: its folder {missing.parent} does not exist" in captured.err
    assert captured.out == "" and ".tmp" not in captured.err
    profile = tmp_path / "p.csv"
    profile.write_text("".join(f"{k},{k}\n" for k in range(8)))
    assert main(["track", str(profile), "--plot", str(tmp_path)]) == 2
    assert f"{tmp_path}: is a folder, not a file" in capsys.readouterr().err
    afile = tmp_path / "afile"
    afile.write_text("")
    spec = Path(__file__).resolve().parents[1] / "examples" / "study_sensitivity.toml"
    assert main(["study", str(spec), "--out", str(afile)]) == 2
    captured = capsys.readouterr()
    assert f"--out {afile}: exists and is not a directory" in captured.err
    assert "Study" not in captured.out


@pytest.mark.slow
def test_track_names_the_nearest_classes_and_plots(tmp_path, capsys):
    from fmu_carbody.track import synthesise_profile

    p = synthesise_profile(
        "fra_class2", 3000.0, seed=1, shortest_wavelength=1.0, random_amplitudes=True
    )
    path = tmp_path / "fra2.csv"
    # Written in millimetres with the unit in the header.
    rows = (f"{s:.17g},{1e3 * z:.17g}\n" for s, z in zip(p.distance, p.elevation, strict=True))
    path.write_text("distance_m,irregularity_mm\n" + "".join(rows))
    assert main(["track", str(path), "--detrend", "none"]) == 0
    out = capsys.readouterr().out
    assert "Nearest FRA class: 2 (fra_class2)" in out and "Nearest German level:" in out
    assert (tmp_path / "fra2.csv.psd.png").exists()
    assert main(["track", str(path), "--band", "D2", "--plot", str(tmp_path / "d2.png")]) == 0
    assert "band 25–70 m" in capsys.readouterr().out
    assert main(["track", str(path), "--band", "D9"]) == 2
    assert "band = 'D9'" in capsys.readouterr().err
    assert main(["track", str(path), "--units", "m"]) == 2
    assert "declares the irregularity in mm" in capsys.readouterr().err


def test_simulate_checks_the_new_options_before_running(tmp_path, capsys):
    out = str(tmp_path / "o")
    assert main(["simulate", "--band-segment", "1", "--out", out, "--fmu", "x.fmu"]) == 2
    assert "--band-segment 1: band-method segments must be" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    with pytest.raises(SystemExit) as exc:  # argparse's own choice check
        main(["simulate", "--standard", "nmv", "--out", out])
    assert exc.value.code == 2
    assert "--standard: invalid choice: 'nmv'" in capsys.readouterr().err


def test_a_speed_above_any_railway_is_warned_about(capsys):
    assert main(["ride", "--speed", "20000", "--positions", "12.25"]) == 0
    err = capsys.readouterr().err
    assert "warning: --speed 20000 km/h is above any wheel–rail vehicle (> 650 km/h" in err
    assert main(["ride", "--speed", "350", "--positions", "12.25"]) == 0
    assert "warning" not in capsys.readouterr().err


def test_version_is_the_installed_distributions(capsys):
    """``fmu-carbody --version`` prints the one version, which the installed metadata (from
    pyproject's dynamic version) repeats."""
    from importlib.metadata import version

    import fmu_carbody

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"fmu-carbody {fmu_carbody.__version__}"
    assert version("fmu_carbody") == fmu_carbody.__version__
