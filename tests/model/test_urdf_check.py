"""Tests of rtdic.model.urdf_check: every malformed URDF fails with its reason, real robots pass."""

from __future__ import annotations

import os
import re

import numpy as np
import pinocchio as pin
import pytest
from example_robot_data.robots_loader import ROBOTS, UR3Loader, getModelPath

from rtdic.errors import UrdfError
from rtdic.model.urdf_check import check_inertia, validate_urdf, validate_urdf_string
from tests.helpers import TWO_LINK_URDF, WELDED_ROOT_URDF

INERTIA = '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'
BASE = f'<link name="base"><inertial><mass value="1"/>{INERTIA}</inertial></link>'
LIMIT = '<limit effort="10" velocity="2"/>'


def robot(*parts: str, name: str = "r") -> str:
    """A URDF with a good ``base`` link followed by ``parts``."""
    return f'<robot name="{name}">\n' + "\n".join([BASE, *parts]) + "\n</robot>\n"


def link(name: str, inertial: str = "") -> str:
    return f'<link name="{name}">{inertial}</link>'


def inertial(mass: str | None = "1", inertia: str = INERTIA, origin: str = "") -> str:
    mass_el = f'<mass value="{mass}"/>' if mass is not None else ""
    return f"<inertial>{origin}{mass_el}{inertia}</inertial>"


def tensor(ixx, iyy, izz, ixy=0, ixz=0, iyz=0) -> str:
    return f'<inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/>'


def joint(name: str, parent: str, child: str, jtype: str = "revolute", extra: str = LIMIT) -> str:
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/>'
        f'<child link="{child}"/><axis xyz="0 0 1"/>{extra}</joint>'
    )


def arm(child_inertial: str) -> str:
    """Base plus one revolute link carrying ``child_inertial``."""
    return robot(joint("j1", "base", "l1"), link("l1", child_inertial))


# (id, URDF text, expected message, whether Pinocchio itself rejects the file)
BAD = [
    ("root-not-robot", '<sdf version="1.6"><model name="m"/></sdf>', "root element is <sdf>", 1),
    ("robot-unnamed", "<robot>" + BASE + "</robot>", "<robot> has no name attribute", 1),
    ("no-links", '<robot name="r"></robot>', "the robot has no <link>", 1),
    ("link-unnamed", robot("<link/>"), "<link> number 2 (after link 'base') has no name", 1),
    ("link-duplicate", robot(BASE), "duplicate link name 'base'", 1),
    (
        "joint-unnamed",
        robot(link("l1"), '<joint type="fixed"><parent link="base"/><child link="l1"/></joint>'),
        "<joint> number 1 (the first one) has no name",
        1,
    ),
    (
        "joint-duplicate",
        robot(
            link("l1"),
            link("l2"),
            joint("j", "base", "l1", "fixed"),
            joint("j", "base", "l2", "fixed"),
        ),
        "duplicate joint name 'j'",
        1,
    ),
    (
        "joint-no-type",
        robot(link("l1"), '<joint name="j"><parent link="base"/><child link="l1"/></joint>'),
        "joint 'j' has no type attribute",
        1,
    ),
    (
        "joint-unknown-type",
        robot(link("l1"), joint("j", "base", "l1", "hinge")),
        "joint 'j' has unknown type 'hinge'; known types: continuous, fixed, floating",
        1,
    ),
    (
        "joint-type-case",
        robot(link("l1"), joint("j", "base", "l1", "Revolute")),
        "joint 'j' has unknown type 'Revolute'",
        1,
    ),
    (
        "joint-no-parent",
        robot(link("l1"), '<joint name="j" type="fixed"><child link="l1"/></joint>'),
        "joint 'j' has no <parent link=...> element",
        1,
    ),
    (
        "parent-undefined",
        robot(link("l1"), joint("j", "ghost", "l1")),
        "joint 'j': parent link 'ghost' is not defined; the links are: base, l1",
        1,
    ),
    (
        "child-undefined",
        robot(joint("j", "base", "ghost")),
        "joint 'j': child link 'ghost' is not defined; the links are: base",
        1,
    ),
    (
        "revolute-no-limit",
        robot(link("l1"), joint("j", "base", "l1", "revolute", extra="")),
        "joint 'j' is revolute but has no <limit effort=... velocity=...>",
        1,
    ),
    (
        "prismatic-no-limit",
        robot(link("l1"), joint("j", "base", "l1", "prismatic", extra="")),
        "joint 'j' is prismatic but has no <limit",
        1,
    ),
    (
        "limit-no-velocity",
        robot(link("l1"), joint("j", "base", "l1", extra='<limit effort="1"/>')),
        "joint 'j': <limit> has no velocity attribute",
        1,
    ),
    (
        "limit-not-number",
        robot(link("l1"), joint("j", "base", "l1", extra='<limit effort="1" velocity="fast"/>')),
        "joint 'j': <limit velocity> is 'fast', not a number",
        1,
    ),
    (
        "limit-negative-effort",
        robot(link("l1"), joint("j", "base", "l1", extra='<limit effort="-1" velocity="1"/>')),
        "joint 'j': <limit effort> is -1; it must be >= 0",
        1,
    ),
    (
        "origin-two-numbers",
        robot(link("l1"), joint("j", "base", "l1", extra=LIMIT + '<origin xyz="1 2"/>')),
        "joint 'j': <origin> xyz='1 2' must be three numbers",
        1,
    ),
    (
        "axis-zero",
        robot(
            link("l1"),
            '<joint name="j" type="continuous"><parent link="base"/><child link="l1"/>'
            '<axis xyz="0 0 0"/></joint>',
        ),
        "joint 'j': <axis xyz='0 0 0'> has length 0; a joint axis must be a unit vector",
        0,
    ),
    (
        "axis-tiny",
        robot(link("l1"), joint("j", "base", "l1").replace('"0 0 1"', '"0 0 1e-300"')),
        "joint 'j': <axis xyz='0 0 1e-300'> has length 1e-300; a joint axis must be a unit",
        0,
    ),
    (
        "axis-huge",
        robot(link("l1"), joint("j", "base", "l1").replace('"0 0 1"', '"0 0 1e300"')),
        "joint 'j': <axis xyz='0 0 1e300'> has length 1e+300; a joint axis must be a unit",
        0,
    ),
    (
        "floating-mid-chain",
        robot(link("l1"), link("l2"), joint("j1", "base", "l1"),
              joint("free", "l1", "l2", "floating", extra="")),
        "joint 'free' is a floating joint; rtdic models fixed-base arms",
        0,
    ),
    (
        "floating-at-root",
        robot(link("l1"), joint("j", "base", "l1", "floating", "")),
        "joint 'j' is a floating joint",
        0,
    ),
    (
        "mimic-unknown-joint",
        robot(link("l1"), joint("j1", "base", "l1", extra=LIMIT + '<mimic joint="ghost"/>')),
        "joint 'j1': <mimic joint='ghost'> names no joint of the robot",
        0,
    ),
    (
        "two-parents",
        robot(
            link("l1"),
            link("l2"),
            joint("a", "base", "l1", "fixed"),
            joint("b", "base", "l2", "fixed"),
            joint("c", "l1", "l2", "fixed"),
        ),
        "link 'l2' has more than one parent: joint 'b' (parent 'base') and joint 'c' (parent 'l1')",
        0,
    ),
    (
        "forest",
        robot(link("island")),
        "2 root links (links without a parent joint): base, island",
        1,
    ),
    (
        "cycle",
        robot(
            link("l1"),
            link("l2"),
            joint("a", "l1", "l2", "fixed"),
            joint("b", "l2", "l1", "fixed"),
        ),
        "the joints form a cycle: l2 -> l1 -> l2",
        0,
    ),
    (
        "self-loop",
        robot(joint("a", "base", "base", "fixed")),
        "no root link: the joints form a cycle: base -> base",
        1,
    ),
    ("mass-missing", arm(inertial(mass=None)), "link 'l1': <inertial> has no <mass value=...>", 0),
    ("mass-not-number", arm(inertial(mass="heavy")), "link 'l1': <mass value> is 'heavy'", 0),
    ("mass-blank-padded", arm(inertial(mass=" 1.5")), "link 'l1': <mass value> is ' 1.5'", 0),
    ("mass-inf", arm(inertial(mass="inf")), "link 'l1': <mass value> is 'inf', not a number", 0),
    ("mass-negative", arm(inertial(mass="-2")), "link 'l1': mass is -2 kg; it must be > 0", 0),
    (
        "mass-zero-with-inertia",
        arm(inertial(mass="0")),
        "link 'l1': mass is 0 kg; it must be > 0 (or 0 with an all-zero inertia tensor",
        0,
    ),
    ("inertia-missing", arm(inertial(inertia="")), "link 'l1': <inertial> has no <inertia", 0),
    (
        "inertia-attribute-missing",
        arm(inertial(inertia='<inertia ixx="1" iyy="1" izz="1"/>')),
        "link 'l1': <inertia ixy> is missing",
        0,
    ),
    (
        "inertia-not-number",
        arm(inertial(inertia=tensor("1", "1", "1e-3x"))),
        "link 'l1': <inertia izz> is '1e-3x', not a number",
        0,
    ),
    (
        "inertia-indefinite",
        arm(inertial(inertia=tensor(1, 1, 1, ixy=2))),
        "link 'l1': inertia tensor is not positive definite: principal moments [-1, 1, 3] kg m^2",
        0,
    ),
    (
        "inertia-negative-diagonal",
        arm(inertial(inertia=tensor(-1, 2, 2))),
        "link 'l1': inertia tensor is not positive definite: principal moments [-1, 2, 2]",
        0,
    ),
    (
        "inertia-triangle",
        arm(inertial(inertia=tensor(1, 1, 3))),
        "link 'l1': inertia tensor violates the triangle inequality: principal moments "
        "[1, 1, 3] kg m^2, but the two smallest sum to 2 < 3",
        0,
    ),
    (
        "inertia-rank-one",
        arm(inertial(inertia=tensor(0, 0, 1))),
        "link 'l1': inertia tensor violates the triangle inequality: principal moments [0, 0, 1]",
        0,
    ),
    (
        "inertial-origin-bad",
        arm(inertial(origin='<origin xyz="0 0 a"/>')),
        "link 'l1': inertial <origin> xyz='0 0 a' must be three numbers",
        0,
    ),
]


@pytest.mark.parametrize(("text", "message"), [(b[1], b[2]) for b in BAD], ids=[b[0] for b in BAD])
def test_bad_urdf_is_rejected_with_reason(tmp_path, text, message):
    """Each malformed URDF file raises UrdfError naming the file and the offending element."""
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(UrdfError, match=re.escape(f"{path}: {message}")) as info:
        validate_urdf(path)
    assert info.value.path == str(path)
    assert info.value.reason.startswith(message)


@pytest.mark.parametrize("text", [b[1] for b in BAD if b[3]], ids=[b[0] for b in BAD if b[3]])
def test_rejections_that_pinocchio_shares(text):
    """Where urdfdom rejects a file too, Pinocchio's own loader fails on it (no invented rule)."""
    with pytest.raises((ValueError, RuntimeError)):
        pin.buildModelFromXML(text)


def test_missing_file():
    """A path that does not exist is reported as such."""
    with pytest.raises(UrdfError, match=r"nowhere\.urdf: file not found"):
        validate_urdf("nowhere.urdf")


def test_directory_is_not_a_file(tmp_path):
    """A directory is rejected as not a regular file."""
    with pytest.raises(UrdfError, match="not a regular file"):
        validate_urdf(tmp_path)


def test_malformed_xml_reports_line():
    """Broken XML is reported with the parser's reason and the line it failed on."""
    text = '<robot name="r">\n  <link name="a">\n  </lnk>\n</robot>\n'
    with pytest.raises(
        UrdfError, match=r"<string>: malformed XML at line 3, column \d+: mismatched"
    ):
        validate_urdf_string(text)


GOOD = [
    ("two-link-style-point-mass", arm(inertial(inertia=tensor(0, 0, 0)))),
    ("massless-frame", arm(inertial(mass="0", inertia=tensor(0, 0, 0)))),
    ("no-inertial", arm("")),
    ("thin-rod", arm(inertial(inertia=tensor(1e-4, 1e-4, 0)))),
    ("flat-plate-rounded", arm(inertial(inertia=tensor(1.0, 2.0, 3.002)))),
    ("rotated-valid-tensor", arm(inertial(inertia=tensor(2, 2, 3, ixy=0.5)))),
    ("number-forms", arm(inertial(mass="+1.", inertia=tensor(".5", "5E-1", "0.5e0")))),
    ("revolute-without-bounds", robot(link("l1"), joint("j", "base", "l1"))),
    (
        "lower-above-upper",
        robot(
            link("l1"),
            joint("j", "base", "l1", extra='<limit effort="1" velocity="1" lower="1" upper="-1"/>'),
        ),
    ),
    ("continuous-no-limit", robot(link("l1"), joint("j", "base", "l1", "continuous", ""))),
    ("planar", robot(link("l1"), joint("j", "base", "l1", "planar", ""))),
    ("single-link", robot()),
    ("robot-name-empty", robot(name="")),
    (
        "comments-and-namespace",
        '<robot xmlns:xacro="http://x" name="r"><!-- c -->' + BASE + "</robot>",
    ),
]


@pytest.mark.parametrize("text", [g[1] for g in GOOD], ids=[g[0] for g in GOOD])
def test_valid_urdf_passes_like_pinocchio(text):
    """URDFs that Pinocchio loads and that are physically valid are not rejected."""
    validate_urdf_string(text)
    pin.buildModelFromXML(text)


def test_physics_can_be_skipped():
    """``physics=False`` keeps the structural checks but accepts an unphysical inertia."""
    validate_urdf_string(arm(inertial(mass="-1", inertia=tensor(1, 1, 3))), physics=False)
    with pytest.raises(UrdfError, match="<mass value> is 'x'"):
        validate_urdf_string(arm(inertial(mass="x")), physics=False)


def test_check_inertia_returns_principal_moments():
    """check_inertia returns the ascending eigenvalues of the tensor it accepts."""
    r = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    moments = check_inertia(r @ np.diag([3.0, 2.0, 4.0]) @ r.T, "body")
    np.testing.assert_allclose(moments, [2.0, 3.0, 4.0])


def test_bundled_two_link_validates():
    """The committed two-link URDF (point masses, zero tensors) passes."""
    validate_urdf(TWO_LINK_URDF)


def erd_urdf(loader: type) -> str:
    """The URDF file of an example-robot-data loader, found without building the robot."""
    sub = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    return os.path.join(getModelPath(sub), sub)


# The arms the brief names. ROBOTS["ur3"] is UR5Loader upstream, so UR3Loader is added.
ARMS = [
    "ur3",
    "ur5",
    "ur10",
    "panda",
    "kinova",
    "xarm7",
    "z1",
    "so100",
    "so101",
    "double_pendulum",
    "asr_twodof",
    "bravo7_no_ee",
    "talos_arm",
]


@pytest.mark.parametrize("name", ARMS)
def test_example_robot_data_arm_validates(name):
    """Each example-robot-data arm passes validation."""
    validate_urdf(erd_urdf(ROBOTS[name]))


def test_example_robot_data_real_ur3_validates():
    """The UR3 URDF proper (not the UR5 that ROBOTS['ur3'] points to) passes."""
    path = erd_urdf(UR3Loader)
    assert path.endswith("ur3_robot.urdf")
    validate_urdf(path)


# Fixed-base example-robot-data models whose URDF has inertias no rigid body can have.
# (tiago's base_antenna_*_link tensors are indefinite too, but the antennas are fixed to the
# root link, welded to the world: accepted with a note, see test_tiago_antennas_are_noted.)
KNOWN_BAD = {
    "allegro_right_hand": "link 'link_3.0': inertia tensor violates the triangle inequality",
    "allegro_left_hand": "link 'link_11.0': inertia tensor violates the triangle inequality",
    "alex_psyonic_hands": (
        "link 'LeftPsyonicAbilityBaseLink': inertia tensor violates the triangle inequality"
    ),
}
# ... and those whose structure is wrong too: a mimic that names no joint (upstream typo).
KNOWN_BAD_STRUCTURE = {
    "alex_psyonic_hands": "joint 'Left_index_q2': <mimic joint='index_q1'> names no joint",
}
FIXED_BASE = sorted(
    name for name, loader in ROBOTS.items() if loader.urdf_filename and not loader.free_flyer
)


@pytest.mark.parametrize("name", FIXED_BASE)
def test_every_fixed_base_example_robot(name):
    """Every fixed-base example-robot-data URDF passes, except the listed unphysical ones."""
    path = erd_urdf(ROBOTS[name])
    if name in KNOWN_BAD:
        with pytest.raises(UrdfError, match=re.escape(KNOWN_BAD[name])):
            validate_urdf(path)
        if name in KNOWN_BAD_STRUCTURE:
            with pytest.raises(UrdfError, match=re.escape(KNOWN_BAD_STRUCTURE[name])):
                validate_urdf(path, physics=False)
        else:
            validate_urdf(path, physics=False)
    else:
        validate_urdf(path)


MASSLESS_TENSOR = inertial(mass="0", inertia=tensor(0.05, 0.06, 0.03))


def test_root_link_welded_to_the_world_accepts_any_inertial_with_a_note():
    """The pybullet iiwa root (mass 0, non-zero tensor) and a link fixed to it pass, with notes."""
    notes = validate_urdf(WELDED_ROOT_URDF)
    assert [n.split("'")[1] for n in notes] == ["lbr_iiwa_link_0", "lbr_iiwa_mount"]
    assert notes[0] == (
        f"{WELDED_ROOT_URDF}: link 'lbr_iiwa_link_0' is welded to the world (the root link, or "
        "fixed to it), so its inertial cannot affect the dynamics: accepted (on a moving link it "
        "would be rejected: mass is 0 kg; it must be > 0 (or 0 with an all-zero inertia tensor "
        "for a massless frame))"
    )
    pin.buildModelFromUrdf(str(WELDED_ROOT_URDF))


def test_welded_root_with_a_non_physical_tensor_is_accepted():
    """A root link's indefinite tensor, or one fixed to the root, is noted, not rejected."""
    bad = inertial(inertia=tensor(1, 1, 1, ixy=2))
    text = ('<robot name="r">' + link("base", bad) + link("plate", bad)
            + joint("weld", "base", "plate", "fixed", "") + link("l1", inertial())
            + joint("j", "plate", "l1") + "</robot>")
    notes = validate_urdf_string(text)
    assert len(notes) == 2 and "not positive definite" in notes[1] and "'plate'" in notes[1]
    assert validate_urdf_string(arm(inertial())) == []


@pytest.mark.parametrize("where", ["moving", "fixed-to-moving"])
def test_the_same_inertial_on_a_link_that_moves_is_still_rejected(where):
    """Mass 0 with a non-zero tensor on a moving link (or one fixed to it) keeps its error."""
    bad_link = "l1" if where == "moving" else "tip"
    parts = [link("l1", MASSLESS_TENSOR if where == "moving" else inertial()),
             joint("j", "base", "l1")]
    if where != "moving":
        parts += [link("tip", MASSLESS_TENSOR), joint("t", "l1", "tip", "fixed", "")]
    with pytest.raises(UrdfError, match=re.escape(
            f"<string>: link '{bad_link}': mass is 0 kg; it must be > 0 (or 0 with an all-zero "
            "inertia tensor for a massless frame)")):
        validate_urdf_string(robot(*parts))


@pytest.mark.parametrize("name", ["tiago", "tiago_dual", "tiago_no_hand"])
def test_tiago_antennas_are_noted(name):
    """Tiago's indefinite antenna tensors sit on links welded to the world: a note each."""
    notes = validate_urdf(erd_urdf(ROBOTS[name]))
    assert notes and all("welded to the world" in n and "antenna" in n for n in notes)
