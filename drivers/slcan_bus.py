"""python-can's ``slcan`` interface with a buffered reader (a backport of python-can PR #2028).

python-can 4.6.1 reads an SLCAN adapter one byte per system call and, whenever nothing is waiting,
blocks for the serial timeout (1 ms by default) — even inside ``recv(timeout=0)`` (python-can
issue #2027, fixed upstream after 4.6.1, not yet released). A board that polls its bus once per
gyro frame then lags: measured here, a board process behind an SLCAN pty received its 250 Hz
encoder estimates up to 11–34 ms late, and its control loop diverged. This subclass reads every
waiting byte at once, hands out one line at a time, and waits for data with ``select`` (no
spinning, no busy timeout) only as long as the caller's ``recv`` timeout allows.

Everything else — commands, bit rates, parsing — is python-can's own. Remove this module once the
pinned python-can includes the upstream fix.
"""

from __future__ import annotations

import select
import time

from can.interfaces.slcan import slcanBus

_TERMINATORS = (0x0D, 0x07)  # OK (CR) and ERROR (BEL) end every SLCAN line


class BufferedSlcanBus(slcanBus):
    """``slcan`` with whole-buffer reads; same constructor arguments as python-can's."""

    def _take_line(self) -> str | None:
        buf = self._buffer
        ends = [i for i in (buf.find(bytes([t])) for t in _TERMINATORS) if i >= 0]
        if not ends:
            return None
        end = min(ends) + 1
        line = bytes(buf[:end]).decode(errors="replace")
        del buf[:end]
        return line

    def _read(self, timeout: float | None) -> str | None:
        port = self.serialPortOrig
        deadline = None if timeout is None else time.monotonic() + max(0.0, timeout)
        while True:
            line = self._take_line()
            if line is not None:
                return line
            waiting = port.in_waiting
            if waiting:
                self._buffer.extend(port.read(waiting))
                continue
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                return None
            try:
                fd = port.fileno()
            except (AttributeError, OSError, ValueError):
                fd = None
            if fd is None:  # a pyserial URL without a descriptor: the port's own read timeout
                self._buffer.extend(port.read(1))
                if deadline is None:
                    continue
            else:
                select.select([fd], [], [], left)
