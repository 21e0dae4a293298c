"""A co-simulation study in Dask workers equals fmu_carbody.cosim.host.simulate called directly."""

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
