"""Child processes that take Ctrl-C (SIGINT) as they would in a terminal.

A shell starts background jobs, and so CI scripts run from one, with SIGINT ignored, and
Python leaves an ignored SIGINT ignored. A test that sends SIGINT to a child therefore
restores the default disposition in the child first, and a test of the in-process handler
installs Python's default handler for its duration: neither depends on how the suite was
started.
"""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager


def _default_sigint() -> None:  # runs in the child between fork and exec
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def popen(cmd: list[str], **kwargs) -> subprocess.Popen:
    """:class:`subprocess.Popen` of a child whose SIGINT has its default disposition."""
    return subprocess.Popen(cmd, preexec_fn=_default_sigint, **kwargs)


@contextmanager
def default_int_handler() -> Iterator[None]:
    """Python's default SIGINT handler (KeyboardInterrupt) in this process, then the previous."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def read_until(stream, marker: bytes, timeout: float = 120.0) -> bytes:
    """What ``stream`` gave until ``marker`` appeared, the child ended or ``timeout`` [s]."""
    seen = b""
    end = time.monotonic() + timeout
    while marker not in seen and time.monotonic() < end:
        chunk = stream.read1(4096)
        if not chunk:  # the child ended
            break
        seen += chunk
    return seen


def interrupted_run(cmd: list[str], timeout: float = 300.0, **kwargs) -> tuple[int, bytes, str]:
    """Run ``cmd`` (a ``--progress`` run), send it SIGINT at its progress bar's first frame
    (its loop has started) and wait: its exit status, stdout and whole stderr."""
    proc = popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kwargs)
    try:
        seen = read_until(proc.stderr, b"step", timeout)
        assert b"step" in seen, seen.decode(errors="replace")
        proc.send_signal(signal.SIGINT)
        stdout, rest = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, stdout, (seen + rest).decode(errors="replace")
