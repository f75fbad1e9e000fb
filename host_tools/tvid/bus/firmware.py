# SPDX-License-Identifier: MIT
"""The ``tvid-fw`` process: finding the binary, its options, spawning, its stderr, stopping.

One owner of the firmware process for every transport: :class:`tvid.bus.canbus.PipeBus` (the
pipe: candump lines on the child's stdin/stdout) and :class:`tvid.bus.links.SocketcanLink`
(SocketCAN: the child talks to the interface itself) both hold a :class:`Firmware`.

    fw = Firmware(args=["--bus", "vcan0", "--quiet"], pipe=False)
    fw.start(ready_timeout=10.0)     # waits for the "tvid-fw: bus ..." line on stderr
    ...
    counters = fw.stop()             # SIGTERM; the exact counters it prints at shutdown

Stderr is drained by a daemon thread (a chatty firmware never blocks on it) into
:attr:`Firmware.stderr_lines` (every lifetime, the last ``stderr_keep`` lines) and
:attr:`Firmware.lifetime_lines` (the current lifetime only), from which :meth:`counters` reads
the ``tvid-fw: counters key=value ...`` line.
"""
from __future__ import annotations

import collections
import os
import re
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import Deque, Dict, List, Optional, Sequence

import can

from tvid.bus.protocol import REPO_ROOT
from tvid.lib.pipeline import Config

__all__ = ["Firmware", "FirmwareExited", "find_firmware", "fw_args_from_config", "innov_args", "parse_counters",
           "READY_RE", "COUNTERS_RE"]

READY_RE = re.compile(r"^tvid-fw: bus ")
COUNTERS_RE = re.compile(r"^tvid-fw: counters (.*)$")


class FirmwareExited(can.CanOperationError):
    """The tvid-fw subprocess is gone (it exited or was killed)."""

    def __init__(self, message: str, returncode: Optional[int]):
        super().__init__(message)
        self.returncode = returncode


def find_firmware(path: Optional[os.PathLike] = None) -> Path:
    """The ``tvid-fw`` binary: ``path`` if given, else ``$TVID_FW``, else
    ``$TVID_BUILD_DIR/firmware_sim/tvid-fw``, else ``<repo>/build/firmware_sim/tvid-fw``,
    else ``tvid-fw`` on ``PATH``. Raises ``FileNotFoundError`` naming every place tried."""
    tried: List[str] = []
    cands: List[Path] = []
    if path:
        cands.append(Path(path))
    else:
        if os.environ.get("TVID_FW"):
            cands.append(Path(os.environ["TVID_FW"]))
        if os.environ.get("TVID_BUILD_DIR"):
            cands.append(Path(os.environ["TVID_BUILD_DIR"]) / "firmware_sim" / "tvid-fw")
        cands.append(REPO_ROOT / "build" / "firmware_sim" / "tvid-fw")
        w = shutil.which("tvid-fw")
        if w:
            cands.append(Path(w))
    for c in cands:
        tried.append(str(c))
        if c.is_file() and os.access(c, os.X_OK):
            return c
    if not path:
        tried.append("tvid-fw on PATH")
    raise FileNotFoundError("tvid-fw not found (tried: " + ", ".join(tried) + "); build it with "
                            "'cmake -S . -B build && cmake --build build --target tvid-fw' or set TVID_FW")


def fw_args_from_config(config: Config, *, reorder: int = 0, max_hold: int = 2,
                        gap_timeout: float = 1.0, quiet: bool = False, ft: bool = False) -> List[str]:
    """tvid-fw options that configure it exactly like ``config`` (``repr`` keeps every double);
    ``ft``: ``--ft`` (expect PlantFt); ``config.sigma``: ``--sigma-level`` (the sigma frames);
    ``config.innov``: ``--innov-*`` (the innovation and verdict frames, :func:`innov_args`);
    ``config.retrieve_every``: ``--retrieve-every``; an empty bank: ``--det none``."""
    c = config
    args = ["--lambda", repr(float(c.lam)), "--p0", repr(float(c.p0)), "--nk", str(int(c.nk)),
            "--t-start", repr(float(c.t_start)), "--t-s", repr(float(c.T)),
            "--input-limit", repr(float(c.input_limit)), "--detect-from", repr(float(c.detect_from)),
            "--reorder", str(int(reorder)), "--max-hold", str(int(max_hold)),
            "--gap-timeout", repr(float(gap_timeout))]
    if c.trace_max is not None:
        args += ["--trace-max", repr(float(c.trace_max))]
    if c.rls_form is not None:   # None: tvid-fw's libtvid default, as Pipeline's of the same precision
        args += ["--rls-form", str(c.rls_form)]
    if tuple(c.theta0) != tuple(Config().theta0):
        raise ValueError("tvid-fw has no --theta0: the firmware always starts from the paper's theta0")
    for d in c.detectors:
        # float() first: a numpy float's repr ("np.float64(0.1)") is no number to tvid-fw
        delta, dT, centre, h, gate = (repr(float(x)) for x in (d.delta, d.dT, d.centre, d.h, d.gate))
        args += ["--det", f"{d.param},{d.method},delta={delta},dT={dT},n_s={int(d.n_s)},"
                          f"centre={centre},side={d.side},h={h}" + (f",gate={gate}" if d.gate else "")]
    if not c.detectors:
        args += ["--det", "none"]       # the first --det replaces tvid-fw's default bank
    if c.sigma:
        d = Config()
        if isinstance(c.sigma_level, dict) or tuple(c.sigma_watch) != tuple(d.sigma_watch):
            raise ValueError("tvid-fw has one --sigma-level for all four parameters and watches "
                             f"{', '.join(d.sigma_watch)}: set Config.sigma_level to one number")
        args += ["--sigma-level", repr(float(c.sigma_level))]   # implies --sigma
    if c.innov is not None:
        args += innov_args(c.innov, c.T)
    if int(c.retrieve_every) != 1:
        args += ["--retrieve-every", str(int(c.retrieve_every))]
    if ft:
        args.append("--ft")
    if quiet:
        args.append("--quiet")
    return args


def innov_args(innov, T: float) -> List[str]:
    """The ``--innov-*`` options of a :class:`tvid.Innovation` (its every field, so tvid-fw's
    defaults do not matter). Its sample counts go as seconds ``N * T``, which tvid-fw rounds back
    to exactly N (``rint(N * T / T)``); its reference's nk and start only when set (None: the
    estimator's, in tvid-fw as in tvid.Config)."""
    from tvid.lib.innov import DIRS_MAX
    dirs = [tuple(float(x) for x in d) for d in innov.directions]
    if not 1 <= len(dirs) <= DIRS_MAX or any(len(d) != 4 for d in dirs):
        raise ValueError(f"Innovation.directions: 1..{DIRS_MAX} vectors of 4 numbers, got {innov.directions!r}")
    sec = lambda n: repr(float(int(n)) * float(T))      # noqa: E731
    args: List[str] = []
    for d in dirs:
        args += ["--innov-dir", ",".join(repr(x) for x in d)]
    args += ["--innov-threshold", repr(float(innov.threshold)), "--innov-dwell", sec(innov.dwell),
             "--innov-bin", sec(innov.bin_len), "--innov-delay-bins", str(int(innov.delay_bins)),
             "--innov-ref-warm", sec(innov.ref_warm), "--innov-v-warm", sec(innov.v_warm),
             "--innov-lambda-s", repr(float(innov.lambda_s)), "--innov-lambda-v", repr(float(innov.lambda_v)),
             "--innov-detect-from", sec(innov.detect_start), "--innov-ref-lambda", repr(float(innov.ref_lambda))]
    if innov.nk is not None:
        args += ["--innov-ref-nk", str(int(innov.nk))]
    if innov.start_sample is not None:
        args += ["--innov-ref-start", sec(innov.start_sample)]
    return args


def parse_counters(lines: Sequence[str]) -> Optional[Dict[str, int]]:
    """The last ``tvid-fw: counters key=value ...`` line of the firmware's stderr, as a dict."""
    for line in reversed(list(lines)):
        m = COUNTERS_RE.match(line.strip())
        if m:
            out = {}
            for tok in m.group(1).split():
                k, _, v = tok.partition("=")
                out[k] = int(v)
            return out
    return None


class Firmware:
    """One ``tvid-fw`` binary and its current process (restartable).

    :param path: the binary (``None``: :func:`find_firmware`).
    :param args: its command-line arguments (``--bus ...`` included).
    :param pipe: connect the child's stdin/stdout to pipes (non-blocking, :attr:`stdin_fd`,
        :attr:`stdout_fd`); otherwise both are ``/dev/null``.
    :param stderr_keep: how many of its last stderr lines to keep.
    :param stderr_path: also append its stderr to this file.
    """

    def __init__(self, path: Optional[os.PathLike] = None, args: Sequence[str] = (), *, pipe: bool = False,
                 env: Optional[dict] = None, stderr_keep: int = 2000,
                 stderr_path: Optional[os.PathLike] = None):
        self.path = find_firmware(path)
        self.args = [str(a) for a in args]
        self.pipe = pipe
        self.env = env
        self.stderr_lines: Deque[str] = collections.deque(maxlen=int(stderr_keep))
        self.lifetime_lines: Deque[str] = collections.deque(maxlen=int(stderr_keep))
        self.stderr_path = stderr_path
        self.proc: Optional[subprocess.Popen] = None
        self.starts = 0
        self._thread: Optional[threading.Thread] = None
        self._ready = threading.Event()

    @property
    def command(self) -> List[str]:
        return [str(self.path), *self.args]

    # --- lifetime ----------------------------------------------------------------------------

    def start(self, ready_timeout: Optional[float] = None) -> None:
        """Spawn the firmware (again, after :meth:`kill` or :meth:`stop`). With
        ``ready_timeout``, wait that long for its ``tvid-fw: bus ...`` line (``RuntimeError``
        naming its last stderr lines if it does not come or the process exits)."""
        if self.alive():
            raise can.CanOperationError("tvid-fw is already running")
        self.reap()
        self._ready.clear()
        self.lifetime_lines.clear()
        io = subprocess.PIPE if self.pipe else subprocess.DEVNULL
        try:
            self.proc = subprocess.Popen(self.command, stdin=io, stdout=io, stderr=subprocess.PIPE,
                                         bufsize=0, env=self.env, close_fds=True)
        except OSError as exc:
            raise can.CanInitializationError(f"cannot start {self.path}: {exc}") from exc
        self.starts += 1
        if self.pipe:
            os.set_blocking(self.proc.stdin.fileno(), False)
            os.set_blocking(self.proc.stdout.fileno(), False)
        self._thread = threading.Thread(target=self._drain_stderr, args=(self.proc.stderr,),
                                        name="tvid-fw-stderr", daemon=True)
        self._thread.start()
        if ready_timeout is not None:
            deadline = time.monotonic() + ready_timeout
            while not self._ready.wait(0.05):
                if self.proc.poll() is not None or time.monotonic() > deadline:
                    rc = self.proc.poll()
                    self.kill()
                    raise RuntimeError(f"{' '.join(self.command[:3])} did not come up (exit {rc}): "
                                       f"{self.tail()}")

    def _drain_stderr(self, stream) -> None:
        fh = open(self.stderr_path, "a", encoding="utf-8") if self.stderr_path else None
        try:
            for raw in iter(stream.readline, b""):
                line = raw.decode("utf-8", "replace").rstrip("\n")
                self.stderr_lines.append(line)
                self.lifetime_lines.append(line)
                if READY_RE.match(line):
                    self._ready.set()
                if fh is not None:
                    fh.write(line + "\n")
                    fh.flush()
        except (OSError, ValueError):
            pass
        finally:
            if fh is not None:
                fh.close()

    @property
    def pid(self) -> Optional[int]:
        return None if self.proc is None else self.proc.pid

    @property
    def returncode(self) -> Optional[int]:
        return None if self.proc is None else self.proc.poll()

    @property
    def stdin_fd(self) -> int:
        return self.proc.stdin.fileno()

    @property
    def stdout_fd(self) -> int:
        return self.proc.stdout.fileno()

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def wait(self, timeout: Optional[float]) -> Optional[int]:
        """Wait up to ``timeout`` for the process to exit; its exit code or None."""
        if self.proc is None:
            return None
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def close_stdin(self) -> None:
        """End of stream for a pipe firmware (it finishes and exits)."""
        if self.proc is not None and self.proc.stdin is not None:
            try:
                self.proc.stdin.close()
            except OSError:
                pass

    def kill(self, sig: int = signal.SIGKILL, timeout: float = 5.0) -> Optional[int]:
        """Send ``sig`` and wait (bounded; then SIGKILL) for the process to exit; its stderr is
        read to the end. Returns the exit code."""
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(sig)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout)
        rc = self.proc.returncode
        self.reap()
        return rc

    def stop(self, timeout: float = 10.0) -> Optional[Dict[str, int]]:
        """SIGTERM (tvid-fw finishes the stream and prints its counters), wait, reap; the
        counters of this lifetime."""
        self.kill(signal.SIGTERM, timeout)
        return self.counters()

    def reap(self) -> None:
        """Close the pipes of an exited process and collect the rest of its stderr."""
        p = self.proc
        if p is None:
            return
        for s in (p.stdin, p.stdout):
            try:
                if s is not None:
                    s.close()
            except OSError:
                pass
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        try:
            if p.stderr is not None:
                p.stderr.close()
        except OSError:
            pass

    # --- what it said ------------------------------------------------------------------------

    def counters(self) -> Optional[Dict[str, int]]:
        """The exact counters the current (or last) lifetime printed at shutdown; None when it
        printed none (still running, or killed by SIGKILL)."""
        return parse_counters(self.lifetime_lines)

    def tail(self, n: int = 5) -> str:
        """Its last ``n`` stderr lines, joined (for error messages)."""
        return " | ".join(list(self.stderr_lines)[-n:]) or "(none)"

    def exited(self) -> FirmwareExited:
        """The exception that says the process is gone, with its exit code and last words."""
        rc = self.wait(1.0)
        return FirmwareExited(f"tvid-fw exited (code {rc}); stderr: {self.tail()}", rc)
