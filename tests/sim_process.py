"""Start ``kirispoon sim`` in a subprocess (real time behind a real port) for tests."""
from __future__ import annotations

import subprocess
import sys
from contextlib import contextmanager


@contextmanager
def sim_process(*args: str):
    """Yield ``(target, process)``; the simulator is stopped on exit."""
    proc = subprocess.Popen([sys.executable, "-m", "firmware_model", "sim", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        target = proc.stdout.readline().strip()
        assert target, proc.stderr.read()
        yield target, proc
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        proc.stdout.close()
        proc.stderr.close()
