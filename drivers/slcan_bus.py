"""python-can's ``slcan`` interface with a buffered reader (a backport of python-can PR #2028).

python-can 4.6.1 reads an SLCAN adapter one byte per system call and, whenever nothing is waiting,
blocks for the serial timeout (1 ms by default) — even inside ``recv(timeout=0)`` (python-can
issue #2027, fixed upstream after 4.6.1, not yet released). A board that polls its bus once per
gyro frame then lags: measured here, a board process behind an SLCAN pty received its 250 Hz
encoder estimates up to 11–34 ms late, and its control loop diverged. This subclass reads every
waiting byte at once, hands out one line at a time, and waits for data with ``select`` (no
spinning, no busy timeout) only as long as the caller's ``recv`` timeout allows.

It also consumes the adapter's acknowledgement of each frame the board sends (``\r``, ``z\r`` or
``Z\r``) instead of returning it as an empty read: python-can's ``recv(timeout=0)`` returns None
for such a line even with frames queued behind it, so a board that drains its bus until None
read one line per ack. A board sending four torques per gyro frame (four acks) then fell behind
the bench's encoder estimates: measured, they reached the firmware 21 ms late (median), up to
100 ms, while the bridge relayed them in 0.2 ms — and the loop diverged under every disturbance.

Everything else — commands, bit rates, parsing — is python-can's own. Remove this module once the
pinned python-can includes both fixes.
"""

from __future__ import annotations

import select
import time

from can.interfaces.slcan import slcanBus

_TERMINATORS = (0x0D, 0x07)  # OK (CR) and ERROR (BEL) end every SLCAN line
_ACKS = frozenset({"\r", "z\r", "Z\r"})


class BufferedSlcanBus(slcanBus):
    """``slcan`` with whole-buffer reads; same constructor arguments as python-can's."""

    acks: int = 0
    """Transmit acknowledgements consumed (see the module docstring)."""

    def _take_line(self) -> str | None:
        buf = self._buffer
        while True:
            ends = [i for i in (buf.find(bytes([t])) for t in _TERMINATORS) if i >= 0]
            if not ends:
                return None
            end = min(ends) + 1
            line = bytes(buf[:end]).decode(errors="replace")
            del buf[:end]
            if line not in _ACKS:
                return line
            self.acks += 1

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
