"""URDF reading: encodings honoured, size and link limits checked before Pinocchio, mimic joints."""

from __future__ import annotations

import re
import time

import pinocchio as pin
import pytest

import rtdic
from rtdic.errors import UrdfError
from rtdic.model.urdf_check import MAX_URDF_LINKS, validate_urdf, validate_urdf_string
from rtdic.model.urdf_text import MAX_URDF_BYTES, decode_urdf, read_urdf
from tests.helpers import TWO_LINK_URDF

INERTIA = '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'


def chain(n_links: int, tip: str = "tip", prolog: str = "") -> str:
    """A URDF: a base, one revolute joint, then ``n_links - 2`` fixed links ending in ``tip``."""
    names = ["base", "l1", *[f"f{i}" for i in range(n_links - 3)], tip]
    links = "".join(
        f'<link name="{n}"><inertial><mass value="1"/>{INERTIA}</inertial></link>' for n in names
    )
    joints = ['<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
              '<axis xyz="0 0 1"/><origin xyz="0 0.5 0"/>'
              '<limit effort="10" velocity="2"/></joint>']
    pairs = zip(names[1:-1], names[2:], strict=True)
    joints += [f'<joint name="fix{i}" type="fixed"><parent link="{a}"/><child link="{b}"/>'
               '<origin xyz="0.1 0 0"/></joint>' for i, (a, b) in enumerate(pairs)]
    return f'{prolog}<robot name="r">{links}{"".join(joints)}</robot>\n'


def test_declared_latin1_is_honoured(tmp_path):
    """A Latin-1 file that says so loads; the link name keeps its accent in rtdic and Pinocchio."""
    path = tmp_path / "latin.urdf"
    path.write_bytes(chain(3, tip="t\xe9te", prolog='<?xml version="1.0" encoding="ISO-8859-1"?>')
                     .encode("latin-1"))
    robot = rtdic.Robot.from_urdf(path, "t\xe9te", ["x"])
    assert "t\xe9te" in robot.frame_names


@pytest.mark.parametrize("codec", ["utf-16", "utf-8-sig", "utf-32"])
def test_byte_order_marks_are_honoured(tmp_path, codec):
    """UTF-16/32 and UTF-8 with a byte-order mark load as the same robot."""
    path = tmp_path / "bom.urdf"
    path.write_bytes(chain(3, tip="\u00fcber").encode(codec))
    assert "\u00fcber" in rtdic.Robot.from_urdf(path, "\u00fcber", ["x"]).frame_names


def test_undeclared_latin1_is_not_utf8(tmp_path):
    """Latin-1 bytes without a declaration: the error gives the byte, its offset and line."""
    text = chain(3, tip="t\xe9te")
    path = tmp_path / "latin.urdf"
    path.write_bytes(text.encode("latin-1"))
    offset = text.index("\xe9")
    with pytest.raises(UrdfError, match=re.escape(
            f"is not valid UTF-8: byte 0xe9 at offset {offset} (line 1); save the file as UTF-8")):
        rtdic.Robot.from_urdf(path, "tip", ["x"])


def test_unknown_declared_encoding(tmp_path):
    """An encoding Python does not know is named."""
    data = chain(3, prolog='<?xml version="1.0" encoding="klingon-8"?>').encode()
    with pytest.raises(UrdfError, match="names encoding 'klingon-8', which Python does not know"):
        decode_urdf(data)


def test_binary_is_refused():
    """Random bytes are not a URDF: a typed error, not a traceback."""
    with pytest.raises(UrdfError):
        validate_urdf_string(bytes(range(256)) * 4)


def test_oversized_file_is_refused_before_reading(tmp_path):
    """A file over MAX_URDF_BYTES is refused from its size, within milliseconds."""
    path = tmp_path / "big.urdf"
    with open(path, "wb") as f:
        f.truncate(MAX_URDF_BYTES + 1)
    start = time.perf_counter()
    with pytest.raises(UrdfError, match=r"is 16\.0 MiB; rtdic reads URDFs up to 16 MiB"):
        read_urdf(path)
    assert time.perf_counter() - start < 0.5
    with pytest.raises(UrdfError, match="rtdic reads URDFs up to 16 MiB"):
        validate_urdf_string("<robot " + " " * MAX_URDF_BYTES + "/>")


def test_too_many_links_is_refused_before_pinocchio(tmp_path):
    """A chain longer than MAX_URDF_LINKS (Pinocchio's parser crashes near 4,000) is an error."""
    path = tmp_path / "long.urdf"
    path.write_text(chain(5000))
    start = time.perf_counter()
    with pytest.raises(UrdfError, match=f"has 5000 links; rtdic accepts at most {MAX_URDF_LINKS}"):
        rtdic.Robot.from_urdf(path, "tip", ["x"])
    assert time.perf_counter() - start < 5.0
    validate_urdf_string(chain(MAX_URDF_LINKS))  # the limit itself is accepted


def test_floating_joint_in_the_chain_is_refused(tmp_path):
    """A floating joint mid-chain (nq = nv + 1) is refused by name, as Pinocchio would accept it."""
    text = chain(4).replace('name="fix0" type="fixed"', 'name="fix0" type="floating"')
    assert pin.buildModelFromXML(text).nq == 8  # Pinocchio builds it
    path = tmp_path / "float.urdf"
    path.write_text(text)
    with pytest.raises(UrdfError, match="joint 'fix0' is a floating joint"):
        rtdic.Robot.from_urdf(path, "tip", ["x"])


def test_mimic_joints_must_be_locked_with_their_leader():
    """Panda's finger joint2 mimics joint1: locked (the default) it loads; unlocked it is named."""
    robot = rtdic.Robot.from_example("panda")
    assert robot.nv == 7
    with pytest.raises(UrdfError, match=re.escape(
            "joint 'panda_finger_joint2' mimics joint 'panda_finger_joint1'; rtdic does not model "
            "mimic couplings")):
        rtdic.Robot.from_example("panda", lock_joints=[])
    with pytest.raises(UrdfError, match="lock both"):
        rtdic.Robot.from_example("panda", lock_joints=["panda_finger_joint2"])


def test_mimic_on_a_fixed_joint_is_inert(tmp_path):
    """A <mimic> inside a fixed joint (Talos' gripper) moves nothing and is accepted."""
    text = chain(4).replace('<origin xyz="0.1 0 0"/></joint>',
                            '<origin xyz="0.1 0 0"/><mimic joint="j1"/></joint>', 1)
    validate_urdf_string(text, locked=())


def test_bundled_urdf_reads_identically(tmp_path):
    """The bundled URDF reads to the same text as Python's own UTF-8 read (minus the prolog)."""
    path = TWO_LINK_URDF
    validate_urdf(path)
    assert read_urdf(path).strip() == re.sub(r"\A\s*<\?xml[^>]*\?>", "", path.read_text()).strip()
