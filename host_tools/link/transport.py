"""One transport interface for the link, chosen by an address string:

    serial:PORT_OR_URL       pyserial serial_for_url (a device path, socket://host:port, loop://, ...)
    tcp:HOST:PORT            a TCP connection (as to the WiFi bridge)
    fd:N                     a connected stream socket this process already holds (the
                             in-process virtual rig's socketpair)
    can:INTERFACE:CHANNEL    python-can bus; frames segmented as wallbot.dbc maps them

Transports move whole link frames as wire bytes (COBS + 0x00); host_tools.link.codec
encodes and validates them. Nothing here interprets a frame beyond its type byte.

Threads: every transport may be used by one reader thread (recv_frame) and one
writer thread (send_frame) at once. Each direction has its own lock, and no
transport changes shared port or socket settings per call (no settimeout on a
shared socket: TCP waits in select() on a blocking socket; a serial port's read
timeout is set once).
"""
from __future__ import annotations

import os
import select
import socket
import threading
import time
from abc import ABC, abstractmethod
from collections import deque
from types import TracebackType

from cobs import cobs

from host_tools.link import can_map
from host_tools.link.codec import MAX_ENCODED, LinkError, MsgType, Reason

_STREAM_CAP = 4 * MAX_ENCODED  # garbage without a delimiter is cut here


class Transport(ABC):
    """send_frame(wire bytes of one frame), recv_frame(timeout s) -> wire bytes or None, close().
    Subclasses implement _send and _recv and call Transport.__init__; its locks let a reader
    and a writer thread share the transport (and frames of two writers never interleave)."""

    def __init__(self) -> None:
        self._send_lock = threading.Lock()
        self._recv_lock = threading.Lock()

    def send_frame(self, frame: bytes) -> None:
        """Sends one frame's wire bytes whole."""
        with self._send_lock:
            self._send(frame)

    def recv_frame(self, timeout: float | None = None) -> bytes | None:
        """The next frame (COBS bytes + 0x00), or None after timeout seconds (None: wait; 0: what
        has arrived already)."""
        with self._recv_lock:
            return self._recv(timeout)

    @abstractmethod
    def _send(self, frame: bytes) -> None: ...

    @abstractmethod
    def _recv(self, timeout: float | None) -> bytes | None: ...

    @abstractmethod
    def close(self) -> None: ...

    def __enter__(self) -> "Transport":
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None) -> None:
        self.close()


class _StreamTransport(Transport):
    """Byte streams (serial, TCP): frames end at 0x00; idle delimiters are skipped."""

    def __init__(self) -> None:
        super().__init__()
        self._buf = bytearray()               # what came after the last delimiter (no 0x00 in it)
        self._frames: deque[bytes] = deque()  # complete frames read and not yet returned

    @abstractmethod
    def _read(self, timeout: float) -> bytes: ...

    def _take(self, data: bytes) -> None:
        """Files what a read brought: each complete frame (with its 0x00; nothing between two
        delimiters is an idle one, skipped), in order, and the rest for the next read. A read
        brings several frames at once (a tick's telemetry and IMU samples): one split for all of
        them instead of a search and a copy of the buffer's rest for each."""
        if b"\x00" not in data:
            self._buf += data
        else:
            *frames, rest = (self._buf + data).split(b"\x00") if self._buf else data.split(b"\x00")
            self._frames.extend(bytes(f) + b"\x00" for f in frames if f)
            self._buf = bytearray(rest)
        if len(self._buf) > _STREAM_CAP:
            self._frames.append(bytes(self._buf) + b"\x00")  # the decoder reports it TOO_LONG
            self._buf.clear()

    def _recv(self, timeout: float | None) -> bytes | None:
        if self._frames:
            return self._frames.popleft()
        deadline = None if timeout is None else time.monotonic() + timeout
        looked = False                   # timeout 0 still looks once at what has arrived
        while True:
            left = 1.0 if deadline is None else deadline - time.monotonic()
            if left <= 0 and looked:
                return None
            looked = True
            self._take(self._read(min(max(left, 0.0), 1.0)))
            if self._frames:
                return self._frames.popleft()


class SerialTransport(_StreamTransport):
    # The port's read timeout is set once: changing it per call reconfigures the port
    # (tcsetattr) under a concurrent write. Ports with a file descriptor (devices,
    # socket://) wait in select() for exactly the time asked; others (loop://, ...)
    # read in slices of this length, so their timeouts may overrun by up to it.
    READ_SLICE_S = 0.02

    def __init__(self, url: str, baudrate: int = 921600) -> None:
        import serial  # pyserial

        super().__init__()
        self._port = serial.serial_for_url(url, baudrate=baudrate, timeout=self.READ_SLICE_S)
        try:
            self._fd: int | None = self._port.fileno()
        except (AttributeError, OSError, ValueError, serial.SerialException):
            self._fd = None

    def _send(self, frame: bytes) -> None:
        self._port.write(frame)
        self._port.flush()

    def _read(self, timeout: float) -> bytes:
        deadline = time.monotonic() + timeout
        while True:
            if self._fd is not None:
                if not select.select([self._fd], [], [], max(timeout, 0.0))[0]:
                    return b""
                try:                    # readable: everything there in one read (the fd is non-blocking)
                    data = os.read(self._fd, 65536)
                except BlockingIOError:
                    return b""
                if data:
                    return data
            elif timeout <= 0.0:        # a port without a fd cannot look without waiting a slice
                return b""
            first = self._port.read(1)  # readable: returns at once (else after READ_SLICE_S)
            if first:
                return first + self._port.read(self._port.in_waiting)
            if self._fd is not None or time.monotonic() >= deadline:
                return b""

    def close(self) -> None:
        self._port.close()


class TcpTransport(_StreamTransport):
    def __init__(self, host: str, port: int, connect_timeout: float = 5.0, sock: socket.socket | None = None) -> None:
        super().__init__()
        self._sock = sock or socket.create_connection((host, port), timeout=connect_timeout)
        self._sock.settimeout(None)  # blocking, once: the reader waits in select(), never via settimeout
        if self._sock.family in (socket.AF_INET, socket.AF_INET6):
            self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def _send(self, frame: bytes) -> None:
        self._sock.sendall(frame)

    def _read(self, timeout: float) -> bytes:
        readable, _, _ = select.select([self._sock], [], [], max(timeout, 0.0))
        if not readable:
            return b""
        data = self._sock.recv(65536)  # readable: returns at once
        if not data:
            raise ConnectionError("tcp: peer closed the connection")
        return data

    def close(self) -> None:
        try:
            self._sock.shutdown(socket.SHUT_RDWR)  # wakes a reader waiting in select()
        except OSError:
            pass
        self._sock.close()


class CanTransport(Transport):
    """node is this end's DBC node ("HOST" or "CONTROLLER"): frames go out under
    its ids, and only the other node's ids are received (a bus hears its own sends)."""

    def __init__(self, interface: str, channel: str, node: str = "HOST", bitrate: int = 500000) -> None:
        import can  # python-can

        super().__init__()
        if node not in can_map.NODES:
            raise ValueError(f"can: node must be one of {can_map.NODES}, not {node!r}")
        self.node = node
        self.bitrate = bitrate
        kwargs: dict[str, object] = {}
        # A virtual bus (UDP multicast) has no bit timing of its own: sends are
        # paced to what the bitrate allows, as a real controller's queue would be,
        # and the receive buffer is enlarged so a burst of segments is not dropped.
        self._virtual = interface == "udp_multicast"
        if self._virtual:
            kwargs["fd"] = False  # classic CAN, as on the bench
        else:
            kwargs["bitrate"] = bitrate
        self._bus = can.Bus(interface=interface, channel=channel, **kwargs)
        if self._virtual:
            _enlarge_rcvbuf(self._bus)
        self._can = can
        self._reasm = can_map.Reassembler()
        self._transfer: dict[MsgType, int] = {}

    def _send(self, frame: bytes) -> None:
        try:
            msg_type = MsgType(cobs.decode(frame.strip(b"\x00"))[1])
        except (cobs.DecodeError, IndexError, ValueError):
            raise LinkError(Reason.UNKNOWN_TYPE, "can: cannot map a frame without a known type") from None
        transfer = self._transfer.get(msg_type, 0)
        self._transfer[msg_type] = (transfer + 1) & 0xF
        start, bits = time.monotonic(), 0
        for k, (frame_id, data) in enumerate(can_map.segment(self.node, msg_type, frame, transfer)):
            self._bus.send(self._can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))
            if self._virtual:
                bits += can_map.frame_bits(frame_id, data)
                if k % 16 == 15:
                    time.sleep(max(0.0, start + bits / self.bitrate - time.monotonic()))

    def _recv(self, timeout: float | None) -> bytes | None:
        deadline = None if timeout is None else time.monotonic() + timeout
        looked = False                   # timeout 0 still looks once at what has arrived
        while True:
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                if looked:
                    return None
                left = 0.0
            looked = True
            msg = self._bus.recv(timeout=left)
            if msg is None:
                return None
            who = can_map.decode_type(msg.arbitration_id)
            if who is None or who[0] == self.node:
                continue
            frame = self._reasm.push(msg.arbitration_id, bytes(msg.data))
            if frame is not None:
                return frame

    def close(self) -> None:
        self._bus.shutdown()


def _enlarge_rcvbuf(bus: object, size: int = 4 << 20) -> None:
    """Best effort: SO_RCVBUFFORCE (root) or SO_RCVBUF on python-can's UDP socket."""
    sock = getattr(getattr(bus, "_multicast", None), "_socket", None)
    if not isinstance(sock, socket.socket):
        return
    for opt in (getattr(socket, "SO_RCVBUFFORCE", None), socket.SO_RCVBUF):
        if opt is None:
            continue
        try:
            sock.setsockopt(socket.SOL_SOCKET, opt, size)
            return
        except OSError:
            continue


def open_transport(address: str, *, node: str = "HOST") -> Transport:
    """Opens serial:PORT_OR_URL, tcp:HOST:PORT or can:INTERFACE:CHANNEL (node: CAN only); also
    fd:N, a connected stream socket this process holds (its own copy of N: the in-process virtual
    rig's socketpair end)."""
    kind, _, rest = address.partition(":")
    if kind == "fd" and rest.isdigit():
        return TcpTransport("", 0, sock=socket.socket(fileno=os.dup(int(rest))))
    if kind == "serial" and rest:
        return SerialTransport(rest)
    if kind == "tcp":
        host, _, port = rest.rpartition(":")
        if host and port.isdigit():
            return TcpTransport(host, int(port))
    if kind == "can":
        interface, _, channel = rest.partition(":")
        if interface and channel:
            return CanTransport(interface, channel, node=node)
    raise ValueError(f"bad link address {address!r}: use serial:PORT_OR_URL, tcp:HOST:PORT or can:INTERFACE:CHANNEL")
