"""A carbody description through the CLI and the studies (docs/design.md §2.7, §8.2):
``--carbody`` on modes, ride and study, ``fmu-carbody carbody``, the study factors."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from fmu_carbody import VehicleParameters
from fmu_carbody.analysis import batch, ride
from fmu_carbody.carbody import load_carbody, write_carbody_toml
from fmu_carbody.cli import main
from fmu_carbody.model.equipment import Equipment
from fmu_carbody.model.fe_beam import beam_carbody
from fmu_carbody.study import parse_spec

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "data" / "fe_carbody.toml"
L, MB = 24.5, 36_000.0
EI = (2 * math.pi * 10.0) ** 2 * (MB / L) * L**4 / 4.730040744862704**4


@pytest.fixture
def carbody_file(tmp_path):
    eq = Equipment(3000.0, 3000.0 * (2 * math.pi * 9.0) ** 2, 2.0e4, 12.25, "tank")
    cb = beam_carbody(
        L, EI, MB / L, n_modes=4, suspension_positions=(3.0, 21.0), equipment=(eq,),
        lumped_masses=((6.0, 1000.0),), n_elements=24,
    )  # fmt: skip
    write_carbody_toml(tmp_path / "car.toml", cb)
    return tmp_path / "car.toml", cb


def test_ride_with_a_carbody_prints_its_indices(carbody_file, capsys):
    path, cb = carbody_file
    assert main(["ride", "--speed", "250", "--carbody", str(path), "--positions", "0,12.25"]) == 0
    out = capsys.readouterr().out
    wz = ride.sperling(VehicleParameters().with_carbody(cb), 250.0, [0.0, 12.25])
    printed = [float(v) for v in re.findall(r"^\s*(?:0|12\.25)\S*\s+(\d+\.\d+)", out, re.M)]
    assert printed == pytest.approx(list(wz), abs=5e-4)


def test_modes_with_a_carbody_lists_equipment_and_modes(carbody_file, capsys):
    path, _ = carbody_file
    assert main(["modes", "--carbody", str(path)]) == 0
    out = capsys.readouterr().out
    assert "equipment tank" in out and "4th bending" in out and "z_e" not in out


@pytest.mark.slow
def test_carbody_command_prints_the_table_and_plots(tmp_path, capsys):
    plot = tmp_path / "shapes.png"
    assert main(["carbody", str(EXAMPLE), "--plot", str(plot), "--sensors", "12.25"]) == 0
    out = capsys.readouterr().out
    cb = load_carbody(EXAMPLE)
    first = re.search(r"^\s+1\s+(\S+)\s+\S+\s+\S+\s+(\S+)\s+(\S+)\s+(\S+)$", out, re.M)
    f, at_s1, at_s2, at_centre = (float(v) for v in first.groups())
    assert f == pytest.approx(cb.frequencies_hz[0], abs=5e-5)
    assert [at_s1, at_s2, at_centre] == pytest.approx(
        list(cb.shape_values(np.array([3.5, 21.0, 12.25]))[0]), rel=1e-4
    )
    assert "12 flexible modes" in out and "NOT checked" in out
    assert plot.stat().st_size > 10_000


@pytest.mark.parametrize("content", ["    -1\n    55\ngarbage\n    -1\n", "[carbody]\nx = 1\n"])
def test_a_bad_carbody_file_fails_and_writes_nothing(tmp_path, capsys, content):
    bad = tmp_path / ("bad.uff" if content.startswith(" ") else "bad.toml")
    bad.write_text(content)
    plot = tmp_path / "shapes.png"
    assert main(["carbody", str(bad), "--plot", str(plot)]) == 2
    assert "bad." in capsys.readouterr().err
    assert not plot.exists()
    assert list(tmp_path.iterdir()) == [bad]
    assert main(["ride", "--speed", "200", "--carbody", str(bad)]) == 2


def test_the_fmu_path_takes_a_carbody_without_the_fixed_parameters(carbody_file):
    """The host sets only what a carbody build leaves tunable (docs/design.md §7.1)."""
    from fmu_carbody.cosim.host import check_run, fmu_parameter_values
    from fmu_carbody.fmu.native.carbody import CARBODY_FIXED

    p = VehicleParameters().with_carbody(carbody_file[1])
    real, integer = fmu_parameter_values(p)
    assert integer == {} and not set(real) & set(CARBODY_FIXED)
    assert real["bogie.half_wheelbase"] == p.half_wheelbase
    assert check_run(p, 200.0, 10.0, 1e-3) == 10_000


# ---------------------------------------------------------------------------- studies
def _spec(path, factors, kind="analytic"):
    return parse_spec(
        {
            "study": {"kind": kind, "positions": [12.25]},
            "base": {"carbody": path.name},
            "factors": factors,
        },
        source="spec",
        root=path.parent,
    )


def test_study_factors_change_the_carbody(carbody_file):
    """equipment_mass/stiffness/damping/position act on the first equipment item and
    carbody_ei_scale multiplies every flexible frequency by √scale (docs/design.md §8.2)."""
    path, cb = carbody_file
    spec = _spec(
        path,
        {
            "equipment_mass": {"values": [2000.0, 4000.0]},
            "equipment_position": {"values": [10.0]},
            "carbody_ei_scale": {"values": [1.0, 1.21]},
            "speed_kmh": {"values": [250.0]},
        },
    )
    assert len(spec.points) == 4
    inputs = [spec.resolve(pt) for pt in spec.points]
    for pt, inp in zip(spec.points, inputs, strict=True):
        q = inp["params"].carbody
        assert q.equipment[0].mass == pt["equipment_mass"]
        assert q.equipment[0].position == 10.0
        assert q.equipment[0].stiffness == cb.equipment[0].stiffness
        scale = math.sqrt(pt["carbody_ei_scale"])
        assert np.allclose(q.frequencies_hz, np.array(cb.frequencies_hz) * scale, rtol=1e-14)
    # The batched method on the study's vehicles equals the per-call one.
    params = [inp["params"] for inp in inputs]
    got = batch.sperling(params, 250.0, [12.25])[:, 0]
    want = [ride.sperling(p, 250.0, [12.25])[0] for p in params]
    assert np.allclose(got, want, rtol=1e-12, atol=0)
    assert len(set(got.round(6))) == 4  # every factor matters


def test_study_carbody_factors_need_a_carbody_with_equipment(tmp_path, carbody_file):
    from fmu_carbody.study import StudySpecError

    with pytest.raises(StudySpecError, match="needs a carbody description"):
        parse_spec(
            {"study": {"positions": [1.0]}, "factors": {"equipment_mass": {"values": [1e3]}}}
        )
    _, cb = carbody_file
    write_carbody_toml(tmp_path / "bare.toml", cb.with_equipment(()))
    with pytest.raises(StudySpecError, match="has no suspended equipment"):
        _spec(tmp_path / "bare.toml", {"equipment_mass": {"values": [1e3]}})
    with pytest.raises(StudySpecError, match=r"base\.carbody"):
        _spec(tmp_path / "missing.toml", {"speed_kmh": {"values": [200.0]}})
