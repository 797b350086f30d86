"""``python -m hybridnav ARGV`` as a real process, forked from one that has already imported
the package and its heavy dependencies (numpy, pandas, pyarrow, pybullet, numba, the SDK).

A fresh interpreter spends about 0.5 s importing those before a bad input is even read, and
tests/test_bad_input.py runs the CLI 76 times (issue 30: CI time). The *zygote* started by
:class:`ForkedCLI` imports them once; each call forks it, and the child runs the package's
``__main__`` with ``sys.argv`` set, its working directory changed and its stdout / stderr on
files of its own, exactly as the console script would, then exits with the CLI's status.
What a test sees is what a fresh process gives: the exit code, stdout and stderr (an
uncaught exception prints its traceback there and exits 1, as Python does), and the files.
Each child starts from the zygote's state, never from another child's, so no case can leak
into the next.

``FORKED_CLI=0`` in the environment makes every call a fresh ``subprocess.run`` instead
(the same interface), to rule the fork out when a case behaves oddly.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

_ZYGOTE = r"""
import json, os, signal, sys, runpy, traceback
import numpy, pandas, pyarrow.parquet, yaml, pybullet, foxglove  # the start-up a CLI call pays
import hybridnav.cli, hybridnav.experiments.protocols, hybridnav.recording
for line in sys.stdin:
    req = json.loads(line)
    sys.stdout.flush(); sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            signal.alarm(max(1, int(req["timeout"])))  # a hung case ends as a killed process
            os.chdir(req["cwd"])
            for fd, path in ((1, req["out"]), (2, req["err"])):
                f = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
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
            try:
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
        if not self._fresh:
            self._proc = subprocess.Popen([sys.executable, "-c", _ZYGOTE], stdin=subprocess.PIPE,
                                          stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                          text=True, bufsize=1)
        self._dir = tempfile.TemporaryDirectory(prefix="forked_cli_")

    def run(self, argv: list[str], cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
        argv = [str(a) for a in argv]
        if self._fresh:
            return subprocess.run([sys.executable, "-m", "hybridnav", *argv], capture_output=True,
                                  text=True, cwd=cwd, timeout=timeout)
        out, err = Path(self._dir.name) / "stdout", Path(self._dir.name) / "stderr"
        self._proc.stdin.write(json.dumps({"argv": argv, "cwd": str(cwd), "out": str(out),
                                           "err": str(err), "timeout": timeout}) + "\n")
        self._proc.stdin.flush()
        line = self._proc.stdout.readline()
        if not line:
            raise RuntimeError("the forked CLI's zygote died; rerun with FORKED_CLI=0 to see why")
        return subprocess.CompletedProcess([sys.executable, "-m", "hybridnav", *argv],
                                           json.loads(line), out.read_text(errors="replace"),
                                           err.read_text(errors="replace"))

    def close(self) -> None:
        if self._proc is not None:
            self._proc.stdin.close()
            self._proc.wait(timeout=30)
            self._proc = None
        self._dir.cleanup()


_SHARED: ForkedCLI | None = None


def run(argv: list[str], cwd: Path | str | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    """:meth:`ForkedCLI.run` on this test process's zygote, started at the first call and
    ended when the process exits; ``cwd`` defaults to the current directory."""
    global _SHARED
    if _SHARED is None:
        import atexit

        _SHARED = ForkedCLI()
        atexit.register(_SHARED.close)
    return _SHARED.run(argv, Path.cwd() if cwd is None else Path(cwd), timeout)
