"""CI judges a run by its JUnit report when pytest dies of a signal after writing it."""

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / ".ci" / "junit_verdict.py"


@pytest.mark.parametrize(
    ("attrs", "verdict"),
    [
        ('tests="5" failures="0" errors="0" skipped="1"', "pass"),
        ('tests="5" failures="1" errors="0" skipped="0"', "fail"),
        ('tests="5" failures="0" errors="2" skipped="0"', "fail"),
        ('tests="3" failures="0" errors="0" skipped="3"', "fail"),  # nothing ran
        ('tests="0" failures="0" errors="0" skipped="0"', "fail"),  # nothing collected
    ],
)
def test_verdict(tmp_path, attrs, verdict):
    report = tmp_path / "junit.xml"
    report.write_text(f'<testsuites><testsuite name="pytest" {attrs}/></testsuites>')
    out = subprocess.run(
        [sys.executable, str(SCRIPT), str(report)], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == verdict
