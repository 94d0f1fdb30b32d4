"""CAN buses from a spec string, and an endpoint that speaks typed CANSimple over one.

A spec is ``interface:channel[@bitrate]``: ``virtual:bench``, ``socketcan:can0``,
``pcan:PCAN_USBBUS1@1000000``, ``slcan:/dev/pts/5@1000000``, ``udp_multicast:239.74.163.2``.
The interface is always named (no python-can config file or environment default is consulted), so
a spec means the same on every machine. ``@bitrate`` is the CAN bit rate; for ``slcan`` a tty baud
can still be put in the channel as python-can allows (``slcan:/dev/ttyACM0@115200@1000000``).
python-can's ``slcan`` waits ``sleep_after_open`` (2 s by default) after opening the port, for
adapters that reset on open; pass ``sleep_after_open=0`` to :func:`open_bus` for a pty bridge.
``slcan`` opens as :class:`drivers.slcan_bus.BufferedSlcanBus` (python-can's, with the upstream
fix for its byte-at-a-time reader).
"""

from __future__ import annotations

import errno
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import can
from can.interfaces import VALID_INTERFACES

from drivers.serial_link import LinkError
from protocols.cansimple import (
    CODEC,
    CanDecodeCounters,
    CanSimpleCodec,
    DecodeResult,
    EncodableMessage,
)

__all__ = ["CanEndpoint", "CanSpec", "LinkError", "open_bus", "parse_can_spec"]


@dataclass(frozen=True)
class CanSpec:
    """A parsed CAN spec; ``bitrate`` None leaves the interface's own setting."""

    interface: str
    channel: str
    bitrate: int | None = None

    def __str__(self) -> str:
        tail = f"@{self.bitrate}" if self.bitrate is not None else ""
        return f"{self.interface}:{self.channel}{tail}"


def parse_can_spec(spec: str) -> CanSpec:
    """Parse ``interface:channel[@bitrate]`` without opening anything; LinkError if malformed."""
    if not isinstance(spec, str) or not spec.strip():
        raise LinkError(f"CAN link {spec!r}: empty spec (want interface:channel[@bitrate])")
    interface, sep, rest = spec.partition(":")
    if not sep:
        raise LinkError(
            f"CAN link {spec!r}: missing ':channel' (want interface:channel[@bitrate], "
            "e.g. virtual:bench or socketcan:can0)"
        )
    if interface not in VALID_INTERFACES:
        known = ", ".join(sorted(VALID_INTERFACES))
        raise LinkError(f"CAN link {spec!r}: unknown interface {interface!r} (known: {known})")
    channel, bitrate = rest, None
    if "@" in rest:
        head, _, tail = rest.rpartition("@")
        if not tail.isdigit() or int(tail) <= 0:
            raise LinkError(
                f"CAN link {spec!r}: bitrate after '@' must be a positive integer, got {tail!r}"
            )
        channel, bitrate = head, int(tail)
    if not channel.strip():
        raise LinkError(f"CAN link {spec!r}: missing channel after '{interface}:'")
    return CanSpec(interface, channel, bitrate)


def open_bus(spec: str | CanSpec, **kwargs: Any) -> can.BusABC:
    """Open the python-can bus a spec names; extra keyword arguments go to ``can.Bus``."""
    parsed = spec if isinstance(spec, CanSpec) else parse_can_spec(spec)
    args: dict[str, Any] = {"interface": parsed.interface, "channel": parsed.channel}
    if parsed.bitrate is not None:
        args["bitrate"] = parsed.bitrate
    args.update(kwargs)
    try:
        if parsed.interface == "slcan":
            from drivers.slcan_bus import BufferedSlcanBus

            args.pop("interface")
            return BufferedSlcanBus(**args)
        return can.Bus(**args)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise LinkError(
            f"CAN link {str(parsed)!r}: cannot open: {type(exc).__name__}: {exc}{_hint(exc)}"
        ) from exc


def _hint(exc: BaseException) -> str:
    code = getattr(exc, "errno", None)
    if code == errno.EAFNOSUPPORT:
        return " (this kernel has no SocketCAN; use an slcan pty bridge or a virtual bus)"
    if code == errno.ENODEV:
        return " (no such network interface; see `ip link`)"
    return ""


class CanEndpoint:
    """Typed CANSimple over a python-can bus: encode on send, decode (never raising) on receive.

    ``counters`` counts decode outcomes; ``sent``, ``received`` (data and remote frames that
    reached the decoder), ``bad`` (those that did not decode) and ``error_frames`` (bus error
    frames, not decoded) count frames.
    """

    def __init__(
        self, bus: can.BusABC, codec: CanSimpleCodec = CODEC, *, owns_bus: bool = True
    ) -> None:
        self.bus = bus
        self.codec = codec
        self.owns_bus = owns_bus
        self.counters = CanDecodeCounters()
        self.sent = 0
        self.received = 0
        self.error_frames = 0

    @classmethod
    def open(cls, spec: str | CanSpec, codec: CanSimpleCodec = CODEC, **kwargs: Any) -> CanEndpoint:
        """An endpoint on a bus opened from a spec (closed with the endpoint)."""
        return cls(open_bus(spec, **kwargs), codec, owns_bus=True)

    @property
    def bad(self) -> int:
        return self.counters.error_total

    def send(self, msg: EncodableMessage, timeout: float | None = None) -> None:
        """Encode and send one message; ValueError/TypeError from the codec for a bad message."""
        frame = self.codec.encode_frame(msg)
        self.send_message(
            can.Message(
                arbitration_id=frame.arbitration_id,
                is_extended_id=frame.is_extended_id,
                is_remote_frame=frame.is_remote_frame,
                dlc=frame.dlc,
                data=frame.data,
            ),
            timeout,
        )

    def send_message(self, message: can.Message, timeout: float | None = None) -> None:
        """Send a raw frame (fault injection: wrong DLC, unknown id, …)."""
        self.bus.send(message, timeout)
        self.sent += 1

    def recv(self, timeout: float | None = 0.0) -> tuple[float, DecodeResult] | None:
        """The next frame as (bus timestamp, decoded), or None if none came within ``timeout``."""
        msg = self.bus.recv(timeout)
        while msg is not None and msg.is_error_frame:
            self.error_frames += 1
            msg = self.bus.recv(0.0)
        if msg is None:
            return None
        self.received += 1
        return msg.timestamp, self.codec.decode_frame(msg, self.counters)

    def drain(self, max_frames: int | None = None) -> list[tuple[float, DecodeResult]]:
        """Everything already received, without waiting (at most ``max_frames``)."""
        out: list[tuple[float, DecodeResult]] = []
        while max_frames is None or len(out) < max_frames:
            item = self.recv(0.0)
            if item is None:
                break
            out.append(item)
        return out

    def __iter__(self) -> Iterator[tuple[float, DecodeResult]]:
        """Drained frames, one by one (stops when nothing is waiting)."""
        while (item := self.recv(0.0)) is not None:
            yield item

    def stats(self) -> dict[str, Any]:
        """Plain-data counts for reports."""
        return {
            "sent": self.sent,
            "received": self.received,
            "bad": self.bad,
            "error_frames": self.error_frames,
            "decode": self.counters.as_dict(),
        }

    def close(self) -> None:
        """Shut the bus down if this endpoint owns it."""
        if self.owns_bus:
            self.bus.shutdown()

    def __enter__(self) -> CanEndpoint:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def send_raw(
    bus: can.BusABC,
    arbitration_id: int,
    data: bytes,
    *,
    remote: bool = False,
    extended: bool = False,
    timeout: float | None = None,
) -> bool:
    """Put one classic frame on `bus`; False (not an exception) if the bus refused it."""
    try:
        bus.send(
            can.Message(
                arbitration_id=arbitration_id,
                data=data,
                is_remote_frame=remote,
                is_extended_id=extended,
            ),
            timeout=timeout,
        )
    except can.CanError:
        return False
    return True
