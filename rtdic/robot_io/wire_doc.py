"""``docs/wire.md``: the wire format's page, rendered from the tables of :mod:`.wire`."""

from __future__ import annotations

from rtdic.robot_io.wire import (
    COMMAND,
    END_COUNTERS,
    FIELD_DOCS,
    HEADER,
    KINDS,
    LAYOUTS,
    MAGIC,
    VERSION,
    message_dtype,
)

#: What each side does with a bad datagram: (datagram, robot, rtdic drive).
DROPS = (
    ("shorter than a header, wrong magic, or a size that is not its kind's",
     "dropped, `dropped_garbage`", "dropped, `dropped_garbage`"),
    ("another version", "dropped, `dropped_version`", "dropped, `dropped_version`"),
    ("another session", "dropped, `dropped_session`", "dropped, `dropped_session`"),
    ("from another address or port than the session's peer", "dropped, `dropped_source`",
     "dropped, `dropped_source`"),
    ("`HELLO` with a wrong token", "dropped, `dropped_token`", "—"),
    ("`STATE` with `seq` not above the last one (out of order, repeated)", "—",
     "dropped, `dropped_stale`; the watchdog trips after `safety.stale_periods` cycles "
     "without a new state"),
    ("`COMMAND` for a cycle not yet sent, or with a non-finite torque",
     "dropped, `dropped_garbage`", "—"),
    ("`COMMAND` answering a state already answered", "ignored, `late`", "—"),
    ("a `STATE` with a non-finite or out-of-range value", "—",
     "the safety layer trips (safe stop)"),
)

_TYPES = {"<u2": "uint16", "<u4": "uint32", "<u8": "uint64", "<i8": "int64", "<f8": "float64"}

INTRO = """# rtdic's wire format (version {version})

The format between `rtdic drive` and a robot: `rtdic robot` (the config's plant in its own
process) speaks it, and so can a C++ or ROS 2 bridge to real hardware. This page is rendered
from the tables of `rtdic/robot_io/wire.py` (`python -m rtdic.robot_io.wire_doc`); a test checks
that it is current.

* **Transport**: UDP datagrams, one message per datagram, fixed size per kind. The robot binds
  the loopback (`127.0.0.1`) unless started with `--allow-remote`.
* **Byte order**: little-endian; fields packed in the order below, no padding. `float64` is
  IEEE 754 binary64: values cross the wire bit for bit.
* **Header** (every message, 24 bytes): magic `{magic}`, the version, the kind, the
  session id, a sequence number.
* **Sizes**: `nq` (configuration) and `nv` (velocity, torque) are the robot's, announced in
  `WELCOME`; a message's size follows from its kind and them.

## Session

1. The client sends `HELLO` (session 0) with the robot's per-run **token** (32 hex digits the
   robot prints and writes to `--token-file`), every 0.2 s until answered.
2. The robot answers `WELCOME` (three copies) with a random non-zero session id, its joints in
   `q` order, its cycle, its clock and the command window. One client per session: a `HELLO`
   with a wrong token, a datagram from any other address or port, of another session or
   version, is **dropped and counted** (the first few of each kind logged), never applied.
3. Every cycle `k` the robot sends `STATE` with `seq = k`; the client answers `COMMAND` with
   the `seq` of the state it answers.
   * `lockstep` clock: the robot integrates cycle `k` once the command for `k` arrived
     (hardware-in-the-loop stepping; bit for bit the simulation).
   * `realtime` clock: `STATE k` leaves at `t0 + k·period` on the robot's clock; a command
     counts for cycle `k` if it arrives within `window` seconds of it. The cycle applies the
     latest command the robot has: without the one for `k`, it is a **missed** cycle
     (counted) and the previous command is held. A command for an earlier cycle is **late**
     (counted; applied if it is the newest).
4. Either side ends with `END` (the robot's carries its counters). A robot that receives no
   command for `lost_after` (0.5 s) ends the session.

## What a receiver does with a bad datagram

{drops}

## Messages
"""


def _table(kind: int | None) -> str:
    """The header's rows (``kind`` None) or one kind's rows after the header."""
    fields = HEADER if kind is None else LAYOUTS[kind]
    dt = message_dtype(COMMAND if kind is None else kind, 2, 7)
    rows = ["| offset | field | type | count | meaning |", "|---|---|---|---|---|"]
    for name, typ, shape in fields:
        count = " × ".join(str(d) for d in shape) or "1"
        ctype = _TYPES.get(typ, f"{int(typ[1:])} bytes" if typ.startswith("S") else typ)
        text = FIELD_DOCS[name].replace("|", "\\|")
        off = dt.fields[name][1] if dt.fields and _fixed(fields, name) else "…"
        rows.append(f"| {off} | `{name}` | {ctype} | {count} | {text} |")
    return "\n".join(rows)


def _fixed(fields: tuple, name: str) -> bool:
    """Whether ``name``'s offset does not depend on nq/nv."""
    for n, _, shape in fields:
        if n == name:
            return True
        if any(isinstance(d, str) for d in shape):
            return False
    return True


def render() -> str:
    """The page."""
    drops = "\n".join(["| datagram | robot | `rtdic drive` |", "|---|---|---|",
                        *(f"| {a} | {b} | {c} |" for a, b, c in DROPS)])
    intro = INTRO.format(version=VERSION, magic=MAGIC.decode(), drops=drops)
    parts = [intro, "### Header (every message)\n", _table(None), ""]
    for kind, name in KINDS.items():
        size = message_dtype(kind, 0, 0).itemsize
        var = [(n, s) for n, _, s in LAYOUTS[kind] if any(isinstance(d, str) for d in s)]
        grow = " + ".join(f"8·{d}" for _, s in var for d in s if isinstance(d, str))
        parts += [f"### {name} (kind {kind}): {size} bytes" + (f" + {grow}" if grow else ""),
                  "", _table(kind), ""]
    parts += ["Each kind's fields follow the 24-byte header.", "",
              "`END.counters`, in order: " + ", ".join(f"`{c}`" for c in END_COUNTERS) + ".",
              "", "Offsets marked … follow the variable-size fields before them.", ""]
    return "\n".join(parts)


if __name__ == "__main__":  # pragma: no cover
    print(render(), end="")
