# SPDX-License-Identifier: MIT
"""python-can transport to a ``tvid-fw --bus pipe`` subprocess (interface name ``tvid-pipe``).

The firmware simulator's pipe port reads CAN frames as candump ``-L`` lines on its stdin and
writes the frames it transmits, in the same format, on its stdout (diagnostics on stderr).
:class:`PipeBus` is a :class:`can.BusABC` that owns such a process, so every python-can tool
(``can.Notifier``, ``can.Logger``, ``can.BufferedReader``...) talks to the firmware exactly as
it would over SocketCAN::

    import can
    with can.Bus(interface="tvid-pipe", channel="build/firmware_sim/tvid-fw") as bus:
        bus.send(can.Message(arbitration_id=200, is_extended_id=False, data=...))
        reply = bus.recv(timeout=1.0)

``channel`` is the path of the ``tvid-fw`` binary; ``None`` (or ``""``) looks it up with
:func:`find_firmware`. Extra firmware options go in ``fw_args``.

Design points
    * No reader thread on the data path: ``recv`` ``select``\\ s on the child's stdout, reads
      whatever is there into a buffer and hands out one frame per call (one ``read`` per burst).
    * ``send`` can never deadlock against a firmware that is blocked writing its own output:
      while the child's stdin is full it keeps draining the child's stdout into the receive
      buffer. ``send(timeout=...)`` bounds the wait (``can.CanOperationError`` when exceeded).
    * The process (spawn, stderr, exit, counters) belongs to a
      :class:`tvid.bus.firmware.Firmware` (:attr:`PipeBus.firmware`); its stderr is drained by
      a daemon thread into :attr:`PipeBus.stderr_lines` (the last ``stderr_keep`` lines) so a
      chatty firmware cannot block on it. Lines are written and parsed by
      :mod:`tvid.bus.candump`.
    * Lines the parser does not accept (anything but a classic-CAN candump ``-L`` frame) are
      counted in :attr:`PipeBus.bad_lines` and kept in :attr:`PipeBus.bad_samples`, never
      silently turned into frames.
    * ``timestamps="host"`` (default) stamps received frames with the host's ``time.time()`` at
      the moment they were read; ``"fw"`` keeps the timestamp the firmware printed.
    * :meth:`kill` and :meth:`start` stop and restart the firmware (fault tests: the firmware
      dies mid-run and comes back); :meth:`shutdown` closes stdin (end of stream), waits
      ``shutdown_timeout`` for a clean exit, then terminates, then kills.
"""
from __future__ import annotations

import collections
import errno
import os
import select
import signal
import time
from typing import Deque, List, Optional, Sequence, Tuple

import can

from tvid.bus.candump import format_line, parse_line
from tvid.bus.firmware import Firmware, FirmwareExited, find_firmware

__all__ = ["PipeBus"]


class PipeBus(can.BusABC):
    """A python-can bus whose other end is a ``tvid-fw --bus pipe`` subprocess.

    :param channel: path of the ``tvid-fw`` binary (``None``/``""``: :func:`find_firmware`).
    :param fw_args: extra command-line arguments for the firmware (after ``--bus pipe``).
    :param line_channel: interface name written into the candump lines sent to the firmware.
    :param timestamps: ``"host"`` (receive time on the host) or ``"fw"`` (as printed).
    :param stderr_keep: how many of the firmware's last stderr lines to keep.
    :param stderr_path: also append the firmware's stderr to this file.
    :param shutdown_timeout: seconds to wait for a clean exit after closing stdin.
    :param receive_own_messages: also return every sent frame from ``recv`` (like SocketCAN's
        option of the same name).
    """

    def __init__(self, channel: Optional[str] = None, can_filters=None, *,
                 fw_args: Sequence[str] = (), line_channel: str = "vcan0", timestamps: str = "host",
                 stderr_keep: int = 2000, stderr_path: Optional[os.PathLike] = None,
                 shutdown_timeout: float = 5.0, receive_own_messages: bool = False,
                 env: Optional[dict] = None, **kwargs):
        if timestamps not in ("host", "fw"):
            raise ValueError(f"timestamps must be 'host' or 'fw', not {timestamps!r}")
        self.firmware = Firmware(channel or None, ["--bus", "pipe", *[str(a) for a in fw_args]], pipe=True,
                                 env=env, stderr_keep=stderr_keep, stderr_path=stderr_path)
        self.fw_path = self.firmware.path
        self.line_channel = line_channel
        self._host_ts = timestamps == "host"
        self.shutdown_timeout = float(shutdown_timeout)
        self.receive_own_messages = bool(receive_own_messages)
        self.stderr_lines = self.firmware.stderr_lines
        self.bad_lines = 0
        self.bad_samples: Deque[bytes] = collections.deque(maxlen=20)
        self.tx_count = 0
        self.rx_count = 0
        self._lines: Deque[bytes] = collections.deque()
        self._own: Deque[can.Message] = collections.deque()
        self._partial = b""
        self._eof = False
        self._txbuf = b""
        self._running = False
        self.channel_info = f"tvid-fw pipe: {self.fw_path}"
        super().__init__(channel=str(self.fw_path), can_filters=can_filters, **kwargs)
        self.start()

    # --- process control (the process itself: :class:`tvid.bus.firmware.Firmware`) -----------

    @property
    def command(self) -> List[str]:
        return self.firmware.command

    @property
    def starts(self) -> int:
        return self.firmware.starts

    def start(self) -> None:
        """Spawn the firmware (again, after :meth:`kill`); receive buffers are discarded."""
        self._lines.clear()
        self._partial = b""
        self._txbuf = b""
        self._eof = False
        self.firmware.start()
        self._running = True

    @property
    def pid(self) -> Optional[int]:
        return self.firmware.pid

    @property
    def returncode(self) -> Optional[int]:
        return self.firmware.returncode

    def alive(self) -> bool:
        return self.firmware.alive()

    def kill(self, sig: int = signal.SIGKILL, timeout: float = 5.0) -> Optional[int]:
        """Send ``sig`` to the firmware and wait (bounded) for it to exit; returns its code."""
        self._running = False
        return self.firmware.kill(sig, timeout)

    def counters(self):
        """The exact counters the firmware's current (last) lifetime printed at shutdown."""
        return self.firmware.counters()

    def close_input(self, timeout: float = 5.0) -> Optional[int]:
        """Close the firmware's stdin (end of stream) and wait, bounded, for it to exit;
        everything it writes before exiting stays readable through ``recv``."""
        if not self._running:
            return None
        self._flush_tx(timeout)
        self.firmware.close_stdin()
        deadline = time.monotonic() + timeout
        while not self._eof and time.monotonic() < deadline:
            self._fill(max(0.0, deadline - time.monotonic()))
        rc = self.firmware.wait(max(0.0, deadline - time.monotonic()))
        if rc is not None:
            self.firmware.reap()
            self._running = False
        return rc

    # --- data path -----------------------------------------------------------------------

    def _fill(self, timeout: Optional[float]) -> bool:
        """Wait up to ``timeout`` for output of the firmware; True if new lines arrived."""
        if self._eof or not self._running:
            return False
        fd = self.firmware.stdout_fd
        try:
            r, _, _ = select.select([fd], [], [], timeout)
        except InterruptedError:
            return False
        if not r:
            return False
        return self._read_ready(fd)

    def _read_ready(self, fd: int) -> bool:
        try:
            chunk = os.read(fd, 1 << 16)
        except BlockingIOError:
            return False
        except OSError as exc:
            if exc.errno in (errno.EAGAIN, errno.EINTR):
                return False
            chunk = b""
        if not chunk:
            self._eof = True
            if self._partial:
                self._lines.append(self._partial)
                self._partial = b""
            return False
        data = self._partial + chunk
        parts = data.split(b"\n")
        self._partial = parts.pop()
        self._lines.extend(parts)
        return bool(parts)

    def _exited(self) -> FirmwareExited:
        return self.firmware.exited()

    def _recv_internal(self, timeout: Optional[float]) -> Tuple[Optional[can.Message], bool]:
        if self._own:
            return self._own.popleft(), False
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            while self._lines:
                raw = self._lines.popleft().rstrip(b"\r")
                if not raw.strip():
                    continue
                msg = parse_line(raw, time.time() if self._host_ts else None)
                if msg is None:
                    self.bad_lines += 1
                    self.bad_samples.append(raw)
                    continue
                self.rx_count += 1
                return msg, False
            if self._eof or not self._running:
                raise self._exited()
            self._flush_tx(0.0)
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                if self._fill(0.0):     # time is up: one look without waiting (recv(0) polls)
                    continue
                return None, False
            self._fill(left)

    def recv_lines(self, timeout: Optional[float] = 0.0) -> List[bytes]:
        """Bulk fast path (no ``can.Message`` objects): every complete output line read so far,
        waiting up to ``timeout`` for at least one; parse them with :func:`parse_line` or a
        vectorised reader. Raises :class:`FirmwareExited` once the firmware is gone and
        nothing is left."""
        if not self._lines and not self._eof and self._running:
            self._flush_tx(0.0)
            self._fill(timeout)
        if not self._lines and (self._eof or not self._running):
            raise self._exited()
        out = list(self._lines)
        self._lines.clear()
        self.rx_count += len(out)
        return out

    def pending(self) -> int:
        """Output lines read from the firmware but not yet returned by ``recv``."""
        return len(self._lines)

    def poll(self) -> bool:
        """Read whatever the firmware has written so far without blocking; True if lines wait."""
        if self._running and not self._eof:
            self._fill(0.0)
        return bool(self._lines)

    def send(self, msg: can.Message, timeout: Optional[float] = None) -> None:
        if not self._running or not self.firmware.alive() and self._eof:
            raise self._exited()
        self._txbuf += format_line(msg, self.line_channel, time.time()).encode("ascii")
        self.tx_count += 1
        self._flush_tx(timeout)
        if self.receive_own_messages:
            self._own.append(can.Message(timestamp=time.time(), arbitration_id=msg.arbitration_id,
                                         is_extended_id=msg.is_extended_id, data=bytes(msg.data),
                                         dlc=msg.dlc, channel=self.line_channel, is_rx=False))

    def send_lines(self, lines: bytes, timeout: Optional[float] = None) -> None:
        """Write already formatted candump lines (the benchmark's and fault injector's fast
        path, and the way to feed deliberately malformed lines)."""
        if not self._running:
            raise self._exited()
        self._txbuf += lines
        self._flush_tx(timeout)

    def _flush_tx(self, timeout: Optional[float]) -> None:
        """Write the transmit buffer; while stdin is full, keep draining stdout (no deadlock)."""
        if not self._txbuf or not self._running:
            return
        win = self.firmware.stdin_fd
        rout = self.firmware.stdout_fd
        deadline = None if timeout is None else time.monotonic() + timeout
        while self._txbuf:
            try:
                n = os.write(win, self._txbuf)
                self._txbuf = self._txbuf[n:]
                continue
            except BlockingIOError:
                pass
            except (BrokenPipeError, ValueError, OSError) as exc:
                if isinstance(exc, OSError) and exc.errno in (errno.EAGAIN, errno.EINTR):
                    pass
                else:
                    self._txbuf = b""
                    raise self._exited() from exc
            if timeout == 0.0:
                return          # opportunistic flush: the rest goes out on the next call
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                raise can.CanOperationError(f"send timed out after {timeout} s: tvid-fw is not "
                                            f"reading its input")
            rl = [] if self._eof else [rout]
            r, w, _ = select.select(rl, [win], [], left)
            if r:
                self._read_ready(rout)

    def flush_tx_buffer(self) -> None:
        self._txbuf = b""

    def shutdown(self) -> None:
        if self._is_shutdown:
            return
        try:
            if self._running and self.firmware.alive():
                try:
                    self._flush_tx(1.0)
                except can.CanError:
                    pass
                self.firmware.close_stdin()
                # Drain the remaining output so the firmware never blocks on a full pipe.
                deadline = time.monotonic() + self.shutdown_timeout
                while self.firmware.alive() and time.monotonic() < deadline:
                    if not self._eof:
                        self._fill(0.05)
                        if len(self._lines) > 100000:
                            self._lines.clear()
                    else:
                        time.sleep(0.01)
                if self.firmware.alive():
                    self.firmware.kill(signal.SIGTERM, timeout=2.0)
                if self.firmware.alive():
                    self.firmware.kill(signal.SIGKILL, timeout=2.0)
            self.firmware.reap()
            self._running = False
        finally:
            super().shutdown()

    @staticmethod
    def _detect_available_configs():
        try:
            return [{"interface": "tvid-pipe", "channel": str(find_firmware())}]
        except FileNotFoundError:
            return []
