"""``fmu-carbody simulate`` and ``fmu-carbody demo`` end to end (FMU runs in child processes)."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from fmu_carbody import ride
from fmu_carbody.cli import main
from fmu_carbody.results import FILES

from .host_isolation import died_at_exit, run_cli, run_isolated, run_script

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
LABELS = ("filter (RMS, time domain)", "band (GB 5599, time domain)", "covariance (analytic)")


@pytest.fixture(scope="module")
def fmu(fmu_path):
    # The FMU built once per session by conftest.py.
    return str(fmu_path)


def _check_completed(proc, out):
    # A child killed by the exit abort of DESIGN.md §6 after it finished still counts as
    # complete only if it printed its last line and every file is there (summary.json last).
    assert proc.returncode == 0 or died_at_exit(proc), proc.stderr[-3000:]
    assert "Results saved in" in proc.stdout, proc.stdout + proc.stderr[-3000:]
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)
    return json.loads((out / "summary.json").read_text())


def test_simulate_end_to_end(fmu, tmp_path):
    out = tmp_path / "run"
    proc = run_cli(
        [
            *("simulate", "--speed", "160", "--duration", "20", "--seed", "4", "--fmu", fmu),
            *("--out", str(out)),
        ],
        cwd=tmp_path,
    )
    data = _check_completed(proc, out)
    assert "/20.0k [" in proc.stderr and "step/s" in proc.stderr  # the progress bar (tqdm)
    assert (data["speed_kmh"], data["duration_s"], data["seed"]) == (160.0, 20.0, 4)
    for label in LABELS:
        assert label in proc.stdout
    for where in ("centre", "above bogie 1", "above bogie 2"):
        assert where in proc.stdout
    rows = {r["output"]: r for r in data["comfort"]}
    x = rows["carbody.acc_centre"]["position_m"]
    cov = ride.sperling(None, 160.0, [x], method="covariance")[0]
    assert rows["carbody.acc_centre"]["wz"]["covariance"] == pytest.approx(cov, rel=1e-12)
    assert f"{cov:6.3f}" in proc.stdout
    table = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    assert table.shape[0] == 20_001


def test_simulate_with_profile_params_and_skyhook(fmu, tmp_path):
    from fmu_carbody import VehicleParameters
    from fmu_carbody.host import run_profile
    from fmu_carbody.track import write_profile

    params = tmp_path / "soft.toml"
    VehicleParameters(primary_damping=60e3).to_toml(params)
    profile = write_profile(run_profile(None, 200.0, 15.0), tmp_path / "track.csv")
    out = tmp_path / "run"
    proc = run_cli(
        [
            *("simulate", "--duration", "15", "--profile", str(profile), "--params", str(params)),
            *("--controller", "skyhook", "--gain", "50e3", "--fmu", fmu, "--out", str(out)),
            "--no-progress",
        ],
        cwd=tmp_path,
    )
    data = _check_completed(proc, out)
    assert data["track"] == str(profile) and data["seed"] is None
    assert data["parameters"]["primary_damping"] == 60e3
    assert data["controller"].startswith("Skyhook(gain=50000.0")
    assert all(r["wz"]["covariance"] is None for r in data["comfort"])
    assert "n/a" in proc.stdout


def test_demo_is_the_main_job(tmp_path):
    # As on a fresh install: no FMU yet (empty cache), the demo builds it.
    cache = tmp_path / "cache"
    out = tmp_path / "demo"
    proc = run_cli(
        ["demo", "--out", str(out), "--no-progress"], tmp_path, {"FMU_CARBODY_CACHE": str(cache)}
    )
    data = _check_completed(proc, out)
    assert "Preparing the vehicle FMU" in proc.stdout
    assert data["fmu"].startswith(str(cache))
    assert (data["speed_kmh"], data["duration_s"], data["track"]) == (200.0, 120.0, "german_high")
    for label in LABELS:
        assert label in proc.stdout
    assert "excellent (GB 5599)" in proc.stdout
    # W_z at the three positions (DESIGN.md §5: 2.001 centre, 2.237 / 2.468 above the bogies).
    wz = {r["output"]: r["wz"]["filter"] for r in data["comfort"]}
    expected = {"carbody.acc_centre": 2.001, "carbody.acc_bogie1": 2.237}
    expected["carbody.acc_bogie2"] = 2.468
    for name, value in expected.items():
        assert wz[name] == pytest.approx(value, rel=3e-3)


def test_demo_default_folder_is_results_demo():
    from fmu_carbody.cli import build_parser

    assert build_parser().parse_args(["demo"]).out == "results/demo"


def test_bad_profile_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("distance,z\n0,0\n1,x\n")
    code = main(["simulate", "--profile", str(bad), "--out", str(tmp_path / "o"), "--fmu", "x"])
    assert code == 2
    err = capsys.readouterr().err
    assert f"fmu-carbody simulate: error: {bad}, line 3: irregularity 'x'" in err
    assert not (tmp_path / "o").exists()


def test_bad_speed_is_a_clear_error(tmp_path, capsys):
    code = main(["simulate", "--speed", "-5", "--out", str(tmp_path / "o"), "--fmu", "x.fmu"])
    assert code == 2
    assert "speed_kmh = -5.0: must be positive" in capsys.readouterr().err


def test_too_short_duration_is_a_clear_error(tmp_path, capsys):
    code = main(["simulate", "--duration", "5", "--out", str(tmp_path / "o"), "--fmu", "x.fmu"])
    assert code == 2
    assert "--duration 5: must be at least 12.4 s" in capsys.readouterr().err


def test_track_and_profile_are_exclusive(tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--track", "german_low", "--profile", "p.csv", "--out", "o"])
    assert exc.value.code == 2


def _finished(proc, last_line_start):
    assert proc.returncode == 0 or died_at_exit(proc), proc.stderr[-3000:]
    assert proc.stdout.strip().splitlines()[-1].strip().startswith(last_line_start), proc.stdout


def test_example_fmpy_scripted_equals_the_host(tmp_path):
    env = {"FMU_CARBODY_CACHE": str(tmp_path / "cache")}
    proc = run_script([str(EXAMPLES / "fmpy_scripted.py"), "--duration", "20"], tmp_path, env)
    _finished(proc, "W_z covariance (analytic)")
    wz = float(re.search(r"W_z filter \(RMS, time domain\)\s+([\d.]+)", proc.stdout).group(1))
    host = run_isolated(fmu_path=next((tmp_path / "cache").rglob("*.fmu")), duration_s=20.0)
    # Plain fmpy with the track module's input array = the host with the same track.
    assert wz == pytest.approx(host.sperling("carbody.acc_centre"), abs=6e-4)  # 3 decimals


def test_example_skyhook_lowers_wz_and_saves_its_figure(tmp_path):
    env = {"FMU_CARBODY_CACHE": str(tmp_path / "cache")}
    args = [str(EXAMPLES / "skyhook.py"), "--duration", "40", "--out", str(tmp_path / "sky")]
    proc = run_script(args, tmp_path, env)
    _finished(proc, "figure: ")
    centre = re.search(r"^centre\s+([\d.]+)\s+([\d.]+)", proc.stdout, re.M)
    assert float(centre.group(2)) < float(centre.group(1))
    assert (tmp_path / "sky" / "skyhook.png").read_bytes()[:4] == b"\x89PNG"
