from fmu_carbody import VehicleParameters
from fmu_carbody.cli import main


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
