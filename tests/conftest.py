"""Shared fixtures, and the process-exit guard for FMU-loading test sessions (docs/design.md §6.6).

Process exit with the pythonfmu FMU loaded can abort in glibc ("corrupted double-linked
list") while OpenBLAS worker threads are torn down; measured here: 27 of 60 short fmpy runs
under CPU load without, 0 of 60 with ``OPENBLAS_NUM_THREADS=1``. So:

1. BLAS is single-threaded in the test process: set before anything imports numpy (the
   products in these tests are tiny; threads buy nothing).
2. Once pytest has written its reports and summary, a session that loaded the FMU binary of an
   affected pythonfmu ends with ``os._exit(exitstatus)``, skipping only the native library
   teardown (:mod:`fmu_carbody.fmu.pythonfmu_workarounds`, the one place for it).
3. Child processes that died by that abort after their work and were tolerated are counted and
   reported at the end of the session.
"""

import os
import sys

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def fmu_cache(request, tmp_path_factory):
    """One FMU cache for the whole session, children included (``FMU_CARBODY_CACHE``): each
    FMU is built once, keyed by a digest of its sources, so a cached one is never stale
    (docs/design.md §6.5, §7.6). Kept in pytest's cache, so a later session with the same
    sources builds nothing."""
    cache = getattr(request.config, "cache", None)
    return cache.mkdir("fmu") if cache is not None else tmp_path_factory.mktemp("fmu")


@pytest.fixture(scope="session")
def fmu_env(fmu_cache):
    """Environment for child processes that build or reuse the package's FMUs: the session's
    cache, so that nothing is built twice."""
    return {"FMU_CARBODY_CACHE": str(fmu_cache)}


@pytest.fixture(scope="session")
def native_fmu2(fmu_cache):
    """The product: the native FMI 2.0 FMU (CarbodyVertical.fmu)."""
    from fmu_carbody.fmu import ensure_fmu

    return ensure_fmu(backend="native", fmi_version=2, cache_root=fmu_cache)


@pytest.fixture(scope="session")
def native_fmu3(fmu_cache):
    """The native FMI 3.0 FMU (CarbodyVertical_fmi3.fmu)."""
    from fmu_carbody.fmu import ensure_fmu

    return ensure_fmu(backend="native", fmi_version=3, cache_root=fmu_cache)


def _carbody_data_fmu(fmu_cache, fmi_version: int):
    from .native_support import carbody_fmu, fe_with_equipment

    return carbody_fmu(fmu_cache, fe_with_equipment(12, 2), fmi_version)


@pytest.fixture(scope="session")
def carbody_data_fmu2(fmu_cache):
    """A carbody build of the native FMU (docs/design.md §7.1), FMI 2.0, for this machine's
    platform: the FE carbody of tests.native_support.fe_with_equipment, 12 modes and 2
    suspended items, built once per session (cached by digest)."""
    return _carbody_data_fmu(fmu_cache, 2)


@pytest.fixture(scope="session")
def carbody_data_fmu3(fmu_cache):
    """The same carbody build, FMI 3.0."""
    return _carbody_data_fmu(fmu_cache, 3)


@pytest.fixture(scope="session")
def pythonfmu_fmu(fmu_cache):
    """The pythonfmu FMU (CarbodyVertical_pythonfmu.fmu): the reference implementation."""
    from fmu_carbody.fmu import ensure_fmu

    return ensure_fmu(backend="python", cache_root=fmu_cache)


@pytest.fixture(scope="session")
def track_fmu2(fmu_cache):
    """The native TrackIrregularity FMU, FMI 2.0 (every platform; docs/design.md §9.1)."""
    from fmu_carbody.system import ensure_track_fmu

    return ensure_track_fmu(2, fmu_cache)


@pytest.fixture(scope="session")
def track_fmu3(fmu_cache):
    """The native TrackIrregularity FMU, FMI 3.0."""
    from fmu_carbody.system import ensure_track_fmu

    return ensure_track_fmu(3, fmu_cache)


@pytest.fixture(scope="session")
def skyhook_fmu2(fmu_cache):
    """The native SkyhookController FMU, FMI 2.0 (docs/design.md §9.2)."""
    from fmu_carbody.system import ensure_skyhook_fmu

    return ensure_skyhook_fmu(2, fmu_cache)


@pytest.fixture(scope="session")
def skyhook_fmu3(fmu_cache):
    """The native SkyhookController FMU, FMI 3.0."""
    from fmu_carbody.system import ensure_skyhook_fmu

    return ensure_skyhook_fmu(3, fmu_cache)


@pytest.fixture(scope="session")
def linear_fmu2(fmu_cache):
    """The native LinearController FMU, FMI 2.0, of tests.system_controllers.linear_controller
    (D ≠ 0, saturating; docs/design.md §9.2)."""
    from fmu_carbody.system import ensure_linear_fmu

    from .system_controllers import linear_controller

    return ensure_linear_fmu(linear_controller(), 2, fmu_cache)


@pytest.fixture(scope="session")
def linear_fmu3(fmu_cache):
    """The native LinearController FMU, FMI 3.0, of the same controller."""
    from fmu_carbody.system import ensure_linear_fmu

    from .system_controllers import linear_controller

    return ensure_linear_fmu(linear_controller(), 3, fmu_cache)


@pytest.fixture(scope="session")
def system_package(fmu_cache, tmp_path_factory):
    """The SSP package of `fmu-carbody system --controller skyhook` for a 30 s run (the default
    vehicle and track; transient 10.36 s, then one track period), shared by the system tests."""
    from fmu_carbody.system.ssp import write_ssp

    out = tmp_path_factory.mktemp("ssp") / "ActiveRide.ssp"
    return write_ssp(out, duration_s=30.0, cache_root=fmu_cache)


@pytest.fixture(scope="session")
def python_package(fmu_cache, tmp_path_factory):
    """The package with an exported Python controller reading four carbody outputs (15 s)."""
    from fmu_carbody.system.ssp import write_ssp

    from .system_controllers import SkyhookWithSecondaryDamping

    out = tmp_path_factory.mktemp("python") / "Python.ssp"
    return write_ssp(
        out, controller=SkyhookWithSecondaryDamping(), duration_s=15.0, cache_root=fmu_cache
    )


@pytest.fixture(scope="session")
def fmu_path(native_fmu2):
    """The FMU a user gets by default (``ensure_fmu()``, the host, the CLI): the native one."""
    return native_fmu2


@pytest.fixture(params=["native", "python"])
def both_fmus(request):
    """Each backend's FMI 2.0 FMU in turn, for behaviour both must share: (backend, path)."""
    name = "native_fmu2" if request.param == "native" else "pythonfmu_fmu"
    return request.param, request.getfixturevalue(name)


@pytest.fixture(scope="session")
def native_cache(request, tmp_path_factory):
    """Build cache of the native test programs (probe library, fuzz and host builds), keyed
    by a digest of their sources (tests/native_support.py)."""
    cache = getattr(request.config, "cache", None)
    return cache.mkdir("native") if cache is not None else tmp_path_factory.mktemp("native")


@pytest.fixture
def host_only_native_builds(monkeypatch):
    """Native builds for this machine's platform only (linux64 / x86_64-linux): the whole
    build path (CLI, backends, package, zig) runs, in a second instead of seven."""
    from fmu_carbody.fmu.native import package

    real = package.build
    host = {2: ["linux64"], 3: ["x86_64-linux"]}

    def build(spec, out_dir, fmi_version=2, *, platform_names=None):
        return real(spec, out_dir, fmi_version, platform_names=platform_names or host[fmi_version])

    monkeypatch.setattr(package, "build", build)


@pytest.fixture(scope="session")
def native_probe(native_cache):
    from .native_support import probe_library

    return probe_library(native_cache)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    # Last hook of the session: reports (JUnit XML, terminal summary) are written by now.
    from fmu_carbody.fmu.pythonfmu_workarounds import exit_skipping_native_teardown

    status = getattr(config, "_fmu_exitstatus", None)
    if status is not None and not hasattr(sys, "pypy_version_info"):
        exit_skipping_native_teardown(int(status))


def pytest_sessionfinish(session, exitstatus):
    session.config._fmu_exitstatus = exitstatus


_OUTCOMES: dict[str, str] = {}


def pytest_runtest_logreport(report):
    # The final outcome of each test, for the per-platform lines below (tests/platforms.py).
    if report.when == "call" or report.outcome != "passed":
        _OUTCOMES[report.nodeid] = "xfailed" if hasattr(report, "wasxfail") else report.outcome


def pytest_terminal_summary(terminalreporter):
    from fmu_carbody.fmu.pythonfmu_workarounds import exit_report

    from .platforms import summary_lines

    report = exit_report()
    terminalreporter.write_line(
        report or "0 processes ended by a signal after their work (none tolerated)"
    )
    for line in summary_lines(_OUTCOMES):
        terminalreporter.write_line(line)
