"""The wire format between ``rtdic drive`` and a robot (``rtdic robot``): UDP datagrams.

Every message is one datagram of fixed size: a header, then the fields of its kind, all
little-endian, packed (no padding), in the order of the tables below (one source: the sizes,
the numpy views and ``docs/wire.md`` come from them). ``nq``/``nv`` are the robot's, agreed in
the handshake. Version :data:`VERSION`; a datagram of another version, size, magic or session
is dropped and counted, never applied.

Session: the client sends ``HELLO`` (session 0) with the robot's per-run token; the robot
answers ``WELCOME`` with a random non-zero session id, its joints and its cycle, then sends
``STATE`` every cycle (``seq`` = the cycle, from 0); the client answers each with
``COMMAND`` carrying that ``seq``. Either side ends with ``END``.
"""

from __future__ import annotations

import socket
from dataclasses import dataclass

import numpy as np

from rtdic.errors import RobotIOError

MAGIC = b"RTDC"
VERSION = 1
HELLO, WELCOME, STATE, COMMAND, END = 1, 2, 3, 4, 5
KINDS = {HELLO: "HELLO", WELCOME: "WELCOME", STATE: "STATE", COMMAND: "COMMAND", END: "END"}
CLOCKS = ("realtime", "lockstep")
#: Counters an ``END`` carries, in order.
END_COUNTERS = ("cycles", "missed", "late", "dropped_garbage", "dropped_version",
                "dropped_session", "dropped_source", "dropped_token")

#: (name, numpy type, shape) of each message; shapes may name ``nq``/``nv``.
HEADER = (("magic", "S4", ()), ("version", "<u2", ()), ("kind", "<u2", ()),
          ("session", "<u8", ()), ("seq", "<i8", ()))
LAYOUTS: dict[int, tuple[tuple[str, str, tuple[int | str, ...]], ...]] = {
    HELLO: (("token", "S32", ()),),
    WELCOME: (("nq", "<u4", ()), ("nv", "<u4", ()), ("clock", "<u4", ()),
              ("has_wrench", "<u4", ()), ("period", "<f8", ()), ("window", "<f8", ()),
              ("samples", "<i8", ()), ("joints", "S1024", ())),
    STATE: (("stamp", "<f8", ()), ("q", "<f8", ("nq",)), ("v", "<f8", ("nv",)),
            ("wrench", "<f8", (6,)), ("tau_measured", "<f8", ("nv",))),
    COMMAND: (("tau", "<f8", ("nv",)),),
    END: (("code", "<u4", ()), ("counters", "<u8", (len(END_COUNTERS),)),
          ("text", "S256", ())),
}
#: What each field means, with its unit (``docs/wire.md``).
FIELD_DOCS = {
    "magic": "`RTDC`", "version": "format version", "kind": "message kind",
    "session": "session id from WELCOME (0 in HELLO)",
    "seq": "STATE: the robot's cycle from 0; COMMAND: the STATE it answers",
    "token": "the robot's per-run token, 32 ASCII hex digits",
    "nq": "configuration size", "nv": "velocity/torque size",
    "clock": "0 realtime, 1 lockstep", "has_wrench": "1 when STATE.wrench is measured",
    "period": "the robot's cycle [s]",
    "window": "a COMMAND must arrive within this time after its STATE was sent [s]",
    "samples": "cycles the robot will run (-1: until END)",
    "joints": "joint names in q order, comma-separated UTF-8, zero-padded",
    "stamp": "the robot's time of the state [s]",
    "q": "joint positions [rad | m]", "v": "joint velocities [rad/s | m/s]",
    "wrench": "measured external wrench on the end effector, world axes, at the frame's "
              "origin: force [N], moment [N·m]; NaN when not measured",
    "tau_measured": "the torques applied in the last cycle [N·m | N]; NaN when unknown",
    "tau": "joint torques to apply until the next cycle [N·m | N], gravity included",
    "code": "0 finished, 1 stopped by the sender, 2 error",
    "counters": "END_COUNTERS, in order", "text": "why, UTF-8, zero-padded",
}
END_FINISHED, END_STOPPED, END_ERROR = 0, 1, 2


def message_dtype(kind: int, nq: int, nv: int) -> np.dtype:
    """The packed little-endian numpy dtype of one message of ``kind``."""
    sizes = {"nq": nq, "nv": nv}
    fields = []
    for name, typ, shape in HEADER + LAYOUTS[kind]:
        dims = tuple(sizes[d] if isinstance(d, str) else d for d in shape)
        fields.append((name, typ, dims) if dims else (name, typ))
    return np.dtype(fields)


@dataclass
class Message:
    """A preallocated message: a buffer and writable views of its fields (no per-use allocation).

    ``fields[name]`` is an array view; a scalar field is a view of shape ``(1,)``.
    """

    kind: int
    buffer: bytearray
    fields: dict[str, np.ndarray]

    @classmethod
    def create(cls, kind: int, nq: int, nv: int, buffer: bytearray | None = None) -> Message:
        """A message of ``kind``, over ``buffer`` (shared receive buffer) or a new one."""
        dt = message_dtype(kind, nq, nv)
        buf = bytearray(dt.itemsize) if buffer is None else buffer
        rec = np.frombuffer(buf, dtype=dt, count=1)
        names = dt.names or ()
        fields = {name: rec[name][0] if rec[name].ndim > 1 else rec[name] for name in names}
        msg = cls(kind, buf, fields)
        fields["magic"][0], fields["version"][0], fields["kind"][0] = MAGIC, VERSION, kind
        return msg

    @property
    def size(self) -> int:
        """Bytes of this message."""
        return message_dtype(self.kind, *self._dims()).itemsize

    def _dims(self) -> tuple[int, int]:
        f = self.fields
        nq = f["q"].shape[0] if "q" in f else 0
        nv = f["v"].shape[0] if "v" in f else (f["tau"].shape[0] if "tau" in f else 0)
        return nq, nv


class Inbox:
    """A receive buffer with a view per message kind, and the checks of every datagram.

    :meth:`check` returns the kind of a valid datagram (size, magic, version, session) or a
    negative code counted under :data:`END_COUNTERS`' ``dropped_*``.
    """

    GARBAGE, BAD_VERSION, BAD_SESSION = -1, -2, -3

    def __init__(self, nq: int, nv: int):
        self.sizes = {k: message_dtype(k, nq, nv).itemsize for k in LAYOUTS}
        self.buffer = bytearray(max(self.sizes.values()) + 1)  # +1: an oversize datagram shows
        self.views = {k: Message.create(k, nq, nv, self.buffer) for k in LAYOUTS}
        head = np.frombuffer(self.buffer, dtype=message_dtype(COMMAND, 0, 0), count=1)
        self._magic, self._version = head["magic"], head["version"]
        self._kind, self._session, self.seq = head["kind"], head["session"], head["seq"]
        self._mv = memoryview(self.buffer)
        # the views wrote their own headers: the buffer holds no valid message until received
        self.buffer[:] = bytes(len(self.buffer))

    def check(self, nbytes: int, session: int | None) -> int:
        """The kind of the datagram of ``nbytes`` in the buffer, or a negative drop code.

        ``session`` ``None`` accepts any session (a WELCOME, which brings it).
        """
        if nbytes < 24 or self._mv[:4] != MAGIC:
            return self.GARBAGE
        if int(self._version[0]) != VERSION:
            return self.BAD_VERSION
        kind = int(self._kind[0])
        if self.sizes.get(kind) != nbytes:
            return self.GARBAGE
        if kind != HELLO and session is not None and int(self._session[0]) != session:
            return self.BAD_SESSION
        return kind


def joint_text(names: list[str] | tuple[str, ...]) -> bytes:
    """The WELCOME ``joints`` field for ``names``."""
    text = ",".join(names).encode()
    if len(text) > 1024 or any("," in n for n in names):
        raise RobotIOError("joint names do not fit the WELCOME message (1024 bytes, no commas)")
    return text


def bind_udp(host: str, port: int) -> socket.socket:
    """A UDP socket bound to ``host:port`` (``port`` 0: any free port)."""
    try:
        info = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)[0]
        sock = socket.socket(info[0], socket.SOCK_DGRAM)
        sock.bind(info[4])
        sock.setblocking(False)  # every wait is a select with a deadline
    except OSError as e:
        raise RobotIOError(f"cannot bind udp {host}:{port}: {e.strerror or e}") from e
    return sock


def is_loopback(host: str) -> bool:
    """Whether ``host`` resolves to a loopback address only."""
    import ipaddress

    try:
        addrs = {a[4][0] for a in socket.getaddrinfo(host, None)}
    except OSError:
        return False
    return all(ipaddress.ip_address(str(a).split("%")[0]).is_loopback for a in addrs)


def parse_address(text: str) -> tuple[str, int]:
    """``HOST:PORT`` (or ``udp://HOST:PORT``, ``[::1]:PORT``) as ``(host, port)``."""
    raw = text[len("udp://"):] if text.startswith("udp://") else text
    host, sep, port = raw.rpartition(":")
    if not sep or not port.isdigit() or not 0 < int(port) < 65536 or not host:
        raise RobotIOError(f"robot address must be HOST:PORT, got {text!r}")
    return host.strip("[]"), int(port)
