"""The release (issue 19 §6, docs/design.md §7.8): an sdist and a wheel whose metadata pass
``twine check``; the wheel carries every native FMU prebuilt, and installed into a fresh
environment it runs ``fmu-carbody demo`` with no compiler, within 30 s."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import time
import zipfile
from pathlib import Path

import pytest

import fmu_carbody
from fmu_carbody.fmu.native import prebuilt, toolchain

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
    """sdist and wheel of this checkout, built with this environment (its zig, no download);
    under ``.ci/run`` the pair it built from this checkout (``FMU_CARBODY_DIST``)."""
    version = fmu_carbody.__version__
    names = (f"fmu_carbody-{version}-py3-none-any.whl", f"fmu_carbody-{version}.tar.gz")
    given = os.environ.get("FMU_CARBODY_DIST")
    if given:
        wheel, sdist = (Path(given) / name for name in names)
        assert wheel.is_file() and sdist.is_file(), f"FMU_CARBODY_DIST={given}: no {names}"
        return wheel, sdist
    out = tmp_path_factory.mktemp("dist")
    proc = subprocess.run(
        [sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out), str(ROOT)],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    wheel, sdist = (out / name for name in names)
    assert wheel.is_file() and sdist.is_file(), sorted(p.name for p in out.iterdir())
    return wheel, sdist


@pytest.mark.slow
def test_twine_checks_the_metadata(dist):
    proc = subprocess.run(
        [sys.executable, "-m", "twine", "check", "--strict", *map(str, dist)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.count("PASSED") == 2, proc.stdout


def test_the_wheel_carries_every_default_fmu_prebuilt_for_every_platform(dist):
    """Pure Python otherwise (py3-none-any): each FMU has every platform directory of its FMI
    version and the manifest's digest is the one the installed sources give; the only other
    binaries are the native master loop's, one per platform (docs/design.md §7.7)."""
    wheel, _ = dist
    base = "fmu_carbody/fmu/native/prebuilt/"
    with zipfile.ZipFile(wheel) as zf:
        manifest = json.loads(zf.read(base + "manifest.json"))
        assert manifest["zig"] == toolchain.ZIG_VERSION
        from fmu_carbody.fmu.native import package

        for spec in prebuilt.default_specs():
            for fmi_version in (2, 3):
                name = spec.filename(fmi_version)
                assert manifest["fmus"][name] == package.digest(spec, fmi_version), name
                with zipfile.ZipFile(zf.open(base + name)) as fmu:
                    dirs = {n.split("/")[1] for n in fmu.namelist() if n.startswith("binaries/")}
                platforms = {p.name for p in toolchain.platforms(fmi_version)}
                assert dirs == platforms, (name, dirs)
        native = {n for n in zf.namelist() if n.endswith((".so", ".dll", ".dylib", ".pyd"))}
    from fmu_carbody.cosim import native_loop

    loops = {
        f"{base}{native_loop._folder(p.targets[0])}/fmu_carbody_loop{p.suffix}"
        for p in toolchain.platforms(3)
    }
    assert native == loops, native ^ loops  # the native master loop per platform, nothing else


def _fresh_environment(tmp_path: Path, wheel: Path) -> Path:
    """A new venv holding only the wheel; its dependencies come from this environment's
    site-packages through a .pth line (so no index is needed), which adds that folder to
    sys.path after the venv's own, without running its .pth files (no editable finder)."""
    env = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(env)], check=True, timeout=300)
    python = env / ("Scripts/python.exe" if os.name == "nt" else "bin/python")
    subprocess.run(
        [str(python), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index", str(wheel)],
        check=True,
        timeout=600,
    )
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    (Path(site) / "fmu_carbody_test_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return python


@pytest.mark.slow
def test_the_installed_wheel_runs_the_demo_without_a_compiler_within_30_s(dist, tmp_path):
    """A `ziglang` that fails when run shadows the real one, and the FMU cache starts empty:
    the demo succeeds, in ≤ 30 s, writes nothing to the cache (no build), and its package is
    the installed wheel's; `fmu-carbody build` then writes the wheel's FMU."""
    python = _fresh_environment(tmp_path, dist[0])
    fake = tmp_path / "no_zig" / "ziglang"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("")
    (fake / "__main__.py").write_text("raise SystemExit('zig must not run: the wheel is prebuilt')")
    cache = tmp_path / "cache"
    env = {**os.environ, "FMU_CARBODY_CACHE": str(cache), "PYTHONPATH": str(fake.parent)}
    where = subprocess.run(
        [str(python), "-c", "import fmu_carbody, ziglang; print(fmu_carbody.__file__)"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        check=True,
    ).stdout.strip()
    assert Path(where).is_relative_to(python.parent.parent), where
    t0 = time.perf_counter()
    proc = subprocess.run(
        [
            str(python),
            "-m",
            "fmu_carbody.cli",
            "demo",
            "--no-progress",
            "--out",
            str(tmp_path / "demo"),
        ],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=600,
    )
    elapsed = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    assert not cache.exists() or not any(cache.iterdir()), sorted(cache.rglob("*"))
    summary = json.loads((tmp_path / "demo" / "summary.json").read_text())
    assert summary["loop"] == "native", summary.get("loop")
    assert elapsed <= 30.0, f"demo took {elapsed:.1f} s"
    built = subprocess.run(
        [str(python), "-m", "fmu_carbody.cli", "build", "--out", "dist"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=600,
    )
    assert built.returncode == 0, built.stdout[-2000:] + built.stderr[-3000:]
    with zipfile.ZipFile(dist[0]) as zf:
        shipped = zf.read("fmu_carbody/fmu/native/prebuilt/CarbodyVertical.fmu")
    assert (tmp_path / "dist" / "CarbodyVertical.fmu").read_bytes() == shipped
