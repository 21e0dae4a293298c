"""Ctrl-C during a co-simulation: a KeyboardInterrupt, never a misleading FMU error.

With Python's default SIGINT handler the KeyboardInterrupt is raised wherever the main thread
runs next, which during a run is mostly the FMU's Python slave: pythonfmu then reports
fmi2Fatal (measured: about half of the interrupts of a CLI run ended as "fmi2DoStep returned
fmi2Fatal"). The host defers the first SIGINT to its own loop (host._DeferredInterrupt).
"""

import os
import signal
import subprocess
import sys
import time

import pytest

from fmu_carbody.cosim.host import _DeferredInterrupt

from . import interrupts


def _spin():
    # Python runs signal handlers between bytecodes: give it some.
    for _ in range(10_000):
        pass


@pytest.fixture
def default_sigint():
    # However the suite was started (a background job ignores SIGINT): tests/interrupts.py.
    with interrupts.default_int_handler():
        yield


def test_first_sigint_is_deferred_then_raised_and_the_handler_restored(default_sigint):
    reached = []
    with pytest.raises(KeyboardInterrupt), _DeferredInterrupt() as interrupt:
        os.kill(os.getpid(), signal.SIGINT)
        _spin()
        reached.append(interrupt.requested)  # no KeyboardInterrupt inside: only the flag
    assert reached == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_second_sigint_raises_at_once(default_sigint):
    reached = []
    with pytest.raises(KeyboardInterrupt), _DeferredInterrupt():
        os.kill(os.getpid(), signal.SIGINT)
        _spin()
        reached.append("after the first")
        os.kill(os.getpid(), signal.SIGINT)
        _spin()
        reached.append("after the second")
    assert reached == ["after the first"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_programs_own_handler_is_left_alone(default_sigint):
    calls = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: calls.append(signum))
    try:
        with _DeferredInterrupt() as interrupt:
            os.kill(os.getpid(), signal.SIGINT)
            _spin()
        assert calls == [signal.SIGINT] and not interrupt.requested
    finally:
        signal.signal(signal.SIGINT, previous)


@pytest.mark.slow
def test_ctrl_c_during_simulate_is_a_clean_interruption(both_fmus, tmp_path):
    # Three runs (with the pythonfmu FMU about half of unprotected interrupts end as fmi2Fatal,
    # so three would all look clean by chance one time in eight); 600 s of track take ≥ 5 s to
    # run with it, ≥ 1.5 s with the native FMU. Each gets its Ctrl-C 0.3 s after its own loop
    # started: on a loaded machine one run may start long after another has finished.
    _, fmu_file = both_fmus
    runs = []
    for i in range(3):
        out = tmp_path / f"run{i}"
        cmd = [sys.executable, "-m", "fmu_carbody.cli", "simulate", "--duration", "600"]
        cmd += ["--fmu", str(fmu_file), "--out", str(out), "--progress"]
        pipes = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE}
        runs.append((interrupts.popen(cmd, cwd=tmp_path, **pipes), out))
    try:
        errs = []
        for proc, _ in runs:
            # The bar: the loop has started.
            errs.append(interrupts.read_until(proc.stderr, b"step/s"))
            time.sleep(0.3)
            proc.send_signal(signal.SIGINT)
        for (proc, out), err in zip(runs, errs, strict=True):
            stdout, rest = proc.communicate(timeout=120)
            err = (err + rest).decode(errors="replace")
            assert proc.returncode == 130, err[-3000:]
            assert err.rstrip().endswith("fmu-carbody simulate: interrupted"), err[-3000:]
            assert "Traceback" not in err and "fmi2" not in err, err[-3000:]
            assert b"Results saved" not in stdout
            assert not out.exists()  # the folder made for the run is gone again, empty
    finally:
        for proc, _ in runs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
