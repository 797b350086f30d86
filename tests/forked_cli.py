"""``python -m hybridnav ARGV`` as a real process, forked from one that has already imported
the package and its heavy dependencies (numpy, pandas, pyarrow, pybullet, numba, the SDK).

A fresh interpreter spends about 0.5 s importing those before a bad input is even read, and
tests/test_bad_input.py runs the CLI 76 times (issue 30: CI time). The *zygote* started by
:class:`ForkedCLI` imports them once; each call forks it, and the child runs the package's
``__main__`` with ``sys.argv`` set, its working directory changed and its stdout / stderr on
files of its own, as ``python -m hybridnav`` would, then exits with the CLI's status.
What a test sees is what a fresh process gives: the exit code, stdout and stderr (an
uncaught exception prints its traceback there and exits 1, as Python does), and the files.
The child gets the caller's environment, stdin from /dev/null, a freshly seeded numpy
global RNG, and at its end joins its threads and runs the atexit callbacks, as an
interpreter does. Each child starts from the zygote's state, never from another child's,
so no case can leak into the next. What differs from a fresh interpreter: every child has
the zygote's hash seed (a test of byte-identical reruns runs one of them with
``fresh=True``), the package runs as ``-m`` (the working directory first on ``sys.path``,
as ``python -m hybridnav``, not as the console script), an uncaught KeyboardInterrupt
exits 1, and a case that outlives its timeout raises ``subprocess.TimeoutExpired`` as
``subprocess.run`` does.

``FORKED_CLI=0`` in the environment makes every call a fresh ``subprocess.run`` instead
(the same interface), to rule the fork out when a case behaves oddly.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

_ZYGOTE = r"""
import atexit, json, os, signal, sys, runpy, threading, traceback
import numpy, pandas, pyarrow.parquet, yaml, pybullet, foxglove  # the start-up a CLI call pays
import hybridnav.cli, hybridnav.experiments.protocols, hybridnav.recording
requests = os.fdopen(os.dup(0), "r")
for line in requests:
    req = json.loads(line)
    sys.stdout.flush(); sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            signal.alarm(max(1, int(req["timeout"])))  # a hung case ends as a killed process
            os.environ.clear()
            os.environ.update(req["env"])  # the caller's environment, as subprocess passes it
            numpy.random.seed()  # numpy's global state, fresh as in a new process
            os.chdir(req["cwd"])
            for fd, path, flags in ((0, os.devnull, os.O_RDONLY),
                                    (1, req["out"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC),
                                    (2, req["err"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC)):
                f = os.open(path, flags, 0o644)
                os.dup2(f, fd)
                os.close(f)
            sys.argv = ["hybridnav", *req["argv"]]
            try:
                runpy.run_module("hybridnav", run_name="__main__", alter_sys=True)
                code = 0
            except SystemExit as e:
                if e.code is None:
                    code = 0
                elif isinstance(e.code, int):
                    code = e.code
                else:
                    print(e.code, file=sys.stderr)
                    code = 1
            except BaseException:
                traceback.print_exc()
                code = 1
        finally:
            try:  # what a fresh interpreter does at exit: join threads, run atexit, flush
                threading._shutdown()
                atexit._run_exitfuncs()
                sys.stdout.flush(); sys.stderr.flush()
            finally:
                os._exit(code)
    _, status = os.waitpid(pid, 0)
    print(json.dumps(os.waitstatus_to_exitcode(status)), flush=True, file=sys.__stdout__)
"""


class ForkedCLI:
    """``run(argv, cwd)`` -> ``subprocess.CompletedProcess`` (text stdout and stderr) of
    ``python -m hybridnav *argv`` in ``cwd``; see the module docstring. ``close()`` ends
    the zygote."""

    def __init__(self) -> None:
        self._fresh = os.environ.get("FORKED_CLI", "1") == "0"
        self._proc = None
        self._dir = tempfile.TemporaryDirectory(prefix="forked_cli_")
        self._log = Path(self._dir.name) / "zygote.log"
        self._calls = 0
        if not self._fresh:
            self._start()

    def _start(self) -> None:
        with open(self._log, "w") as log:
            self._proc = subprocess.Popen([sys.executable, "-c", _ZYGOTE], stdin=subprocess.PIPE,
                                          stdout=subprocess.PIPE, stderr=log, text=True, bufsize=1,
                                          start_new_session=True)  # its children: its group

    def run(self, argv: list[str], cwd: Path, timeout: float = 120, *,
            fresh: bool = False) -> subprocess.CompletedProcess:
        argv = [str(a) for a in argv]
        cmd = [sys.executable, "-m", "hybridnav", *argv]
        if self._fresh or fresh:
            return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=timeout)
        if self._proc is None:  # ended after a hang: a new one for the next call
            self._start()
        self._calls += 1  # each call its own files: a leftover grandchild writes elsewhere
        out = Path(self._dir.name) / f"stdout{self._calls}"
        err = Path(self._dir.name) / f"stderr{self._calls}"
        request = {"argv": argv, "cwd": str(Path(cwd).resolve()), "out": str(out), "err": str(err),
                   "timeout": timeout, "env": dict(os.environ)}
        try:
            self._proc.stdin.write(json.dumps(request) + "\n")
            self._proc.stdin.flush()
            ready, _, _ = select.select([self._proc.stdout], [], [], timeout + 30)
            line = self._proc.stdout.readline() if ready else None
        except (BrokenPipeError, OSError):
            line = ""
        if line is None:  # the child's alarm did not end it: end the zygote and its child
            os.killpg(self._proc.pid, signal.SIGKILL)
            self._proc.wait()
            self._proc = None
            raise subprocess.TimeoutExpired(cmd, timeout)
        if not line:
            raise RuntimeError("the forked CLI's zygote died (rerun with FORKED_CLI=0): "
                               + self._log.read_text(errors="replace")[-2000:])
        code = json.loads(line)
        if code == -signal.SIGALRM:  # the child's alarm: the case outlived its timeout
            raise subprocess.TimeoutExpired(cmd, timeout, out.read_bytes(), err.read_bytes())
        result = subprocess.CompletedProcess(cmd, code, out.read_text(), err.read_text())
        out.unlink()
        err.unlink()
        return result

    def close(self) -> None:
        try:
            if self._proc is not None:
                self._proc.stdin.close()
                self._proc.wait(timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            self._proc.kill()
        finally:
            self._proc = None
            self._dir.cleanup()


_SHARED: ForkedCLI | None = None


def run(argv: list[str], cwd: Path | str | None = None, timeout: float = 120, *,
        fresh: bool = False) -> subprocess.CompletedProcess:
    """:meth:`ForkedCLI.run` on this test process's zygote, started at the first call and
    ended when the process exits; ``cwd`` defaults to the current directory; ``fresh``: this
    call in a fresh interpreter (its own hash seed)."""
    global _SHARED
    if _SHARED is None:
        import atexit

        _SHARED = ForkedCLI()
        atexit.register(_SHARED.close)
    return _SHARED.run(argv, Path.cwd() if cwd is None else Path(cwd), timeout, fresh=fresh)
