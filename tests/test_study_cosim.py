"""A co-simulation study in Dask workers equals fmu_carbody.cosim.host.simulate called directly."""

import pytest

from fmu_carbody.cosim.host import simulate
from fmu_carbody.fmu import ensure_fmu
from fmu_carbody.study import local_cluster, parse_spec, read_results, run_study

POSITIONS = [12.25, 3.5]
SPEC = {
    "study": {
        "kind": "cosim",
        "positions": POSITIONS,
        "indices": ["sperling", "sperling_band"],
    },
    "base": {"bending_damping": 0.015},
    "cosim": {"duration_s": 16.0, "step_s": 0.004},
    "factors": {"speed_kmh": {"values": [160.0, 250.0]}, "seed": {"values": [0, 7]}},
}


def _direct(spec, point, simulate=simulate, **kwargs):
    """The point's run through ``simulate`` called directly (16 s at 4 ms, the SPEC's)."""
    inp = spec.resolve(point)
    return simulate(
        params=inp["params"],
        speed_kmh=point["speed_kmh"],
        duration_s=16.0,
        step_s=0.004,
        seed=point["seed"],
        outputs=["sensor.acc[1]", "sensor.acc[2]"],
        sensors=(12.25, 3.5, 3.5),
        progress=False,
        **kwargs,
    )


def test_cosim_study_in_workers_matches_simulate(tmp_path):
    spec = parse_spec(SPEC)
    assert len(spec.points) == 4
    ensure_fmu()  # built once into the cache the workers share
    with local_cluster(2, dashboard_address=":0") as cluster:
        summary = run_study(spec, tmp_path / "run", scheduler=cluster.scheduler_address)
    assert summary.complete and summary.computed == 4 and summary.failed == 0, summary.text()
    t = read_results(tmp_path / "run").to_pydict()
    got = {
        (p, x, ix): v
        for p, x, ix, v in zip(t["point"], t["position_m"], t["index"], t["value"], strict=True)
    }
    assert len(got) == 4 * 2 * 2
    for i, point in enumerate(spec.points):
        r = _direct(spec, point)
        for k, x in enumerate(POSITIONS):
            out = f"sensor.acc[{k + 1}]"
            assert got[i, x, "sperling"] == r.sperling(out, "filter")
            assert got[i, x, "sperling_band"] == r.sperling(out, "band")
    # Different speeds and seeds give different rides (the points really were distinct runs).
    assert len({got[i, 12.25, "sperling"] for i in range(4)}) == 4


@pytest.mark.slow
def test_cosim_study_with_a_carbody_builds_each_description_once_and_agrees_with_analytic(
    tmp_path, fmu_cache, host_only_native_builds, monkeypatch
):
    """A co-simulation study whose base has ``carbody = FILE`` (issue 17 §3): each point runs
    the carbody build of its own description. An equipment factor changes the description
    (one FMU build per value), a suspension factor is an FMU parameter (no build): 4 points, 2
    builds, none in a task. Each point's W_z equals the analytic frequency method of the same
    point within 2 %, the issue's tolerance for a co-simulation against the analytic methods
    (tests/test_host.py): the periodic track makes a_w² over the window a harmonic sum of
    B²|H|²S, and the 20 s window, the Tustin filter and the piecewise-linear track stay well
    inside it."""
    from pathlib import Path

    from fmu_carbody.analysis import ride
    from fmu_carbody.fmu.native import package

    monkeypatch.setenv("FMU_CARBODY_CACHE", str(fmu_cache / "study_carbody"))
    builds = []
    real = package.build
    monkeypatch.setattr(
        package, "build", lambda spec, *a, **k: builds.append(spec) or real(spec, *a, **k)
    )
    toml = Path(__file__).resolve().parent.parent / "examples" / "data" / "fe_carbody.toml"
    spec = parse_spec(
        {
            "study": {"kind": "cosim", "positions": [12.25, 3.5], "indices": ["sperling"]},
            "base": {"carbody": str(toml), "speed_kmh": 250.0},
            "cosim": {"duration_s": 34.0, "step_s": 0.002},
            "factors": {
                "equipment_mass": {"values": [2000.0, 5000.0]},
                "secondary_damping": {"values": [20e3, 40e3]},
            },
        }
    )
    summary = run_study(spec, tmp_path / "run", scheduler="serial", progress=False)
    assert summary.complete and summary.computed == 4 and summary.failed == 0, summary.text()
    assert len(builds) == 2 and all(s.resources for s in builds)  # carbody builds, 2 only
    t = read_results(tmp_path / "run").to_pydict()
    got = {(p, x): v for p, x, v in zip(t["point"], t["position_m"], t["value"], strict=True)}
    for i, point in enumerate(spec.points):
        params = spec.resolve(point)["params"]
        assert params.carbody.equipment[0].mass == point["equipment_mass"]
        want = ride.sperling(params, 250.0, [12.25, 3.5], method="frequency")
        for k, x in enumerate((12.25, 3.5)):
            assert got[i, x] == pytest.approx(want[k], rel=0.02), (point, x)
    # The factors really change the ride (distinct runs, not one FMU reused wrongly).
    assert len({round(got[i, 12.25], 6) for i in range(4)}) == 4


def test_a_skyhook_study_task_runs_in_the_native_loop_with_the_undelayed_law(tmp_path, monkeypatch):
    """A skyhook co-simulation task: the SkyhookController FMU in the native loop, stepped
    first (docs/design.md §7.7): each index the very bits of the Python Skyhook's undelayed
    run through the Python loop."""
    import fmu_carbody.cosim.host as host
    from fmu_carbody.cosim.control import Skyhook

    spec = parse_spec(
        {**SPEC, "cosim": {"duration_s": 16.0, "step_s": 0.004, "controller": "skyhook"}}
    )
    loops = []
    real = host.simulate

    def spy(*args, **kwargs):
        result = real(*args, **kwargs)
        loops.append(result.loop)
        return result

    monkeypatch.setattr(host, "simulate", spy)
    point = spec.points[0]
    rows = spec.evaluator().cosimulate(point)
    assert loops == ["native"], rows
    ref = _direct(spec, point, real, controller=Skyhook(40e3, 10e3), loop="python")
    got = {(r["position_m"], r["index"]): r["value"] for r in rows}
    for k, x in enumerate(POSITIONS):
        assert got[x, "sperling"] == ref.sperling(f"sensor.acc[{k + 1}]", "filter")
        assert got[x, "sperling_band"] == ref.sperling(f"sensor.acc[{k + 1}]", "band")
    # cosim.loop = "python" runs the Python Skyhook in the Python loop: the same rows.
    cosim = {"duration_s": 16.0, "step_s": 0.004, "controller": "skyhook", "loop": "python"}
    python_rows = parse_spec({**SPEC, "cosim": cosim}).evaluator().cosimulate(point)
    assert loops == ["native", "python"]
    assert python_rows == rows
