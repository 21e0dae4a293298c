"""The example scripts are part of the documentation: they must run."""

import runpy
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_custom_vehicle_example(capsys):
    runpy.run_path(str(EXAMPLES / "custom_vehicle.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "1st bending" in out and "16 states" in out
