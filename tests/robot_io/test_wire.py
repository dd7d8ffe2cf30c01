"""The wire format: one source for sizes and views; every bad datagram is classified."""

from __future__ import annotations

import numpy as np
import pytest

from rtdic.errors import RobotIOError
from rtdic.robot_io.driver import check_joints
from rtdic.robot_io.wire import (
    COMMAND,
    HEADER,
    LAYOUTS,
    STATE,
    Inbox,
    Message,
    message_dtype,
    parse_address,
)
from tests.helpers import ROOT


def test_sizes_follow_the_tables():
    """A STATE of a 7-joint arm: 24-byte header + 8·(1 + 7 + 7 + 6 + 7) bytes, packed."""
    assert message_dtype(STATE, 7, 7).itemsize == 24 + 8 * (1 + 7 + 7 + 6 + 7)
    assert message_dtype(COMMAND, 7, 7).itemsize == 24 + 8 * 7
    for kind in LAYOUTS:
        names = message_dtype(kind, 2, 2).names
        assert names[: len(HEADER)] == tuple(h[0] for h in HEADER)


def test_a_message_round_trips_through_an_inbox():
    """Fields written through one message's views read back through the inbox's, bit for bit."""
    out = Message.create(STATE, 2, 2)
    out.fields["session"][0], out.fields["seq"][0] = 77, 5
    out.fields["q"][:] = [0.1, -0.2]
    out.fields["v"][:] = [np.pi, np.nextafter(1.0, 2.0)]
    inbox = Inbox(2, 2)
    inbox.buffer[: len(out.buffer)] = out.buffer
    assert inbox.check(len(out.buffer), 77) == STATE
    got = inbox.views[STATE].fields
    assert got["q"].tolist() == [0.1, -0.2] and got["v"][1] == np.nextafter(1.0, 2.0)
    assert int(inbox.seq[0]) == 5
    assert bytes(out.buffer[:4]) == b"RTDC"
    assert out.buffer[4:6] == (1).to_bytes(2, "little")  # version, little-endian


def test_bad_datagrams_are_classified():
    """Short, wrong magic, wrong size: garbage; another version; another session."""
    inbox = Inbox(2, 2)
    msg = Message.create(COMMAND, 2, 2)
    msg.fields["session"][0] = 9
    n = len(msg.buffer)
    inbox.buffer[:n] = msg.buffer
    assert inbox.check(n, 9) == COMMAND
    assert inbox.check(n, 8) == Inbox.BAD_SESSION
    assert inbox.check(n - 1, 9) == Inbox.GARBAGE
    assert inbox.check(10, 9) == Inbox.GARBAGE
    inbox.buffer[4] = 2
    assert inbox.check(n, 9) == Inbox.BAD_VERSION
    inbox.buffer[:4] = b"XXXX"
    assert inbox.check(n, 9) == Inbox.GARBAGE


def test_addresses():
    """HOST:PORT, udp://HOST:PORT and [::1]:PORT parse; anything else is a clear error."""
    assert parse_address("127.0.0.1:5000") == ("127.0.0.1", 5000)
    assert parse_address("udp://localhost:7") == ("localhost", 7)
    assert parse_address("[::1]:9") == ("::1", 9)
    for bad in ("127.0.0.1", "host:0", "host:99999", ":5"):
        with pytest.raises(RobotIOError, match="HOST:PORT"):
            parse_address(bad)


def test_joint_names_are_checked_in_order(two_link_robot):
    """The driver's joints must be the model's, in order; a mismatch names the joints."""
    check_joints(["joint1", "joint2"], two_link_robot)
    with pytest.raises(RobotIOError, match=r"the robot has \['elbow'\] that the model lacks"):
        check_joints(["joint1", "elbow"], two_link_robot)
    with pytest.raises(RobotIOError, match="position 0 is 'joint2' on the robot and 'joint1'"):
        check_joints(["joint2", "joint1"], two_link_robot)


def test_the_wire_page_is_current():
    """docs/wire.md is what the tables render (python -m rtdic.robot_io.wire_doc)."""
    from rtdic.robot_io.wire_doc import render

    page = ROOT / "docs" / "wire.md"
    assert page.read_text() == render()
