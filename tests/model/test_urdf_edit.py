"""Tests of rtdic.model.urdf_edit: scaled masses and payloads give the dynamics physics predicts."""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from example_robot_data.robots_loader import ROBOTS, getModelPath

from rtdic.errors import DimensionError, UrdfError
from rtdic.model.urdf_check import validate_urdf_string
from rtdic.model.urdf_edit import perturb_urdf
from tests.helpers import TWO_LINK_URDF

M1, M2, L1, L2, G = 0.8, 0.7, 0.6, 0.5, 9.8


def two_link_gravity(q: np.ndarray, m1: float, m2: float) -> np.ndarray:
    """Closed-form g(q) of the planar arm with point masses at the link ends, gravity -y."""
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return np.array([(m1 + m2) * G * L1 * c1 + m2 * G * L2 * c12, m2 * G * L2 * c12])


def gravity_torque(xml: str, q: np.ndarray) -> np.ndarray:
    model = pin.buildModelFromXML(xml)
    model.gravity.linear = np.array([0.0, -G, 0.0])
    return pin.computeGeneralizedGravity(model, model.createData(), q)


def total_mass(model: pin.Model) -> float:
    """Mass of every body, including the fixed root link that Pinocchio gives the universe."""
    return sum(inertia.mass for inertia in model.inertias)


def configurations(n: int = 5) -> np.ndarray:
    return np.random.default_rng(0).uniform(-np.pi, np.pi, size=(n, 2))


@pytest.fixture(scope="module")
def ur5():
    """The UR5 URDF text, its file and the package_dirs its meshes resolve with."""
    loader = ROBOTS["ur5"]
    sub = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    root = getModelPath(sub)
    path = os.path.join(root, sub)
    return Path(path).read_text(), path, [os.path.join(root, "../..")]


def test_unedited_two_link_matches_closed_form():
    """The bundled URDF reproduces the closed-form gravity torque (sanity of the reference)."""
    xml = perturb_urdf(TWO_LINK_URDF)
    for q in configurations():
        np.testing.assert_allclose(gravity_torque(xml, q), two_link_gravity(q, M1, M2), atol=1e-12)


def test_mass_scale_scales_gravity():
    """Scaling every mass by s scales both link masses in g(q) by s."""
    xml = perturb_urdf(TWO_LINK_URDF, mass_scale=1.3)
    for q in configurations():
        expected = two_link_gravity(q, 1.3 * M1, 1.3 * M2)
        np.testing.assert_allclose(gravity_torque(xml, q), expected, atol=1e-12)


def test_payload_at_tip_adds_to_second_mass():
    """A payload m_p at the tip of link 2 adds m_p to m2 in g(q), also after scaling."""
    xml = perturb_urdf(
        TWO_LINK_URDF, mass_scale=0.9, payload_kg=0.25, payload_link="link2",
        payload_xyz=(0.5, 0, 0),
    )
    for q in configurations():
        expected = two_link_gravity(q, 0.9 * M1, 0.9 * M2 + 0.25)
        np.testing.assert_allclose(gravity_torque(xml, q), expected, atol=1e-12)


def test_payload_on_tip_frame_link():
    """A payload on the massless tip link (no inertial) is the same as one at link 2's tip."""
    xml = perturb_urdf(TWO_LINK_URDF, payload_kg=0.4, payload_link="tip")
    for q in configurations():
        np.testing.assert_allclose(
            gravity_torque(xml, q), two_link_gravity(q, M1, M2 + 0.4), atol=1e-12
        )


def test_payload_off_axis_on_first_link():
    """A payload at (a, b) in link 1's frame adds m_p g (a cos q1 - b sin q1) to joint 1 only."""
    m_p, a, b = 0.3, 0.2, 0.1
    xml = perturb_urdf(TWO_LINK_URDF, payload_kg=m_p, payload_link="link1", payload_xyz=[a, b, 0.0])
    for q in configurations():
        extra = np.array([m_p * G * (a * np.cos(q[0]) - b * np.sin(q[0])), 0.0])
        expected = two_link_gravity(q, M1, M2) + extra
        np.testing.assert_allclose(gravity_torque(xml, q), expected, atol=1e-12)


def test_total_mass_and_inertia_scale(ur5):
    """mass_scale multiplies every body's mass and rotational inertia; COMs do not move."""
    xml, _, _ = ur5
    before = pin.buildModelFromXML(xml)
    after = pin.buildModelFromXML(perturb_urdf(xml, mass_scale=1.7))
    assert total_mass(after) == pytest.approx(1.7 * total_mass(before), rel=1e-12)
    for i0, i1 in zip(before.inertias, after.inertias, strict=True):
        assert i1.mass == pytest.approx(1.7 * i0.mass, rel=1e-12)
        np.testing.assert_allclose(i1.lever, i0.lever, atol=1e-12)
        np.testing.assert_allclose(i1.inertia, 1.7 * i0.inertia, atol=1e-12)


def test_payload_adds_exact_mass(ur5):
    """A payload adds exactly payload_kg to the total mass and nothing to the joint tree."""
    xml, _, _ = ur5
    before = pin.buildModelFromXML(xml)
    after = pin.buildModelFromXML(
        perturb_urdf(xml, payload_kg=2.5, payload_link="tool0", payload_xyz=(0, 0, 0.05))
    )
    assert total_mass(after) == pytest.approx(total_mass(before) + 2.5, rel=1e-12)
    assert (after.nq, after.nframes) == (before.nq, before.nframes)


ROTATED = """<robot name="r">
  <link name="base"/>
  <joint name="j" type="continuous"><parent link="base"/><child link="body"/>
    <axis xyz="0.3 -0.5 0.8"/></joint>
  <link name="body">
    <inertial>
      <origin xyz="0.1 -0.2 0.3" rpy="0.4 -0.7 1.1"/>
      <mass value="1.7"/>
      <inertia ixx="0.05" ixy="0.004" ixz="-0.006" iyy="0.07" iyz="0.003" izz="0.09"/>
    </inertial>
  </link>
  {extra}
</robot>"""
AS_CHILD_LINK = """<joint name="p" type="fixed"><parent link="body"/><child link="payload"/>
    <origin xyz="{x} {y} {z}"/></joint>
  <link name="payload"><inertial><mass value="{m}"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>"""


@pytest.mark.parametrize("xyz", [(0.0, 0.0, 0.0), (0.4, 0.1, -0.3), (0.1, -0.2, 0.3)])
def test_merge_equals_pinocchio_fixed_joint_merge(xyz):
    """Merging into a link with a rotated inertial equals Pinocchio's own fixed-joint merge."""
    m_p = 0.9
    merged = pin.buildModelFromXML(
        perturb_urdf(ROTATED.format(extra=""), payload_kg=m_p, payload_link="body", payload_xyz=xyz)
    )
    child = AS_CHILD_LINK.format(x=xyz[0], y=xyz[1], z=xyz[2], m=m_p)
    reference = pin.buildModelFromXML(ROTATED.format(extra=child))
    got, want = merged.inertias[1], reference.inertias[1]
    assert got.mass == pytest.approx(want.mass, rel=1e-14)
    np.testing.assert_allclose(got.lever, want.lever, atol=1e-14)
    np.testing.assert_allclose(got.inertia, want.inertia, atol=1e-14)


def test_edited_urdf_validates_and_keeps_other_text(ur5):
    """The output validates, and mesh paths, joints and visuals are unchanged."""
    xml, _, _ = ur5
    edited = perturb_urdf(xml, mass_scale=0.8, payload_kg=1.0, payload_link="wrist_3_link")
    validate_urdf_string(edited, "edited")

    def meshes(text: str) -> list[str]:
        return [m.get("filename", "") for m in ET.fromstring(text).iter("mesh")]

    assert meshes(edited) == meshes(xml)
    assert len(meshes(xml)) > 0


def test_ur5_with_meshes_builds_after_editing(ur5):
    """The edited UR5 builds, and its visual meshes load with the original package_dirs."""
    xml, _, package_dirs = ur5
    edited = perturb_urdf(xml, mass_scale=1.1, payload_kg=0.5, payload_link="tool0")
    model = pin.buildModelFromXML(edited)
    visual = pin.buildGeomFromUrdfString(
        model, edited, pin.GeometryType.VISUAL, package_dirs=package_dirs
    )
    original = pin.buildModelFromXML(xml)
    assert model.nq == original.nq == 6
    assert visual.ngeoms == 7
    assert all(os.path.isfile(g.meshPath) for g in visual.geometryObjects)


def test_path_and_text_inputs_agree(ur5):
    """A file path (str or Path) and the file's text give the same edited URDF."""
    xml, path, _ = ur5
    kwargs = {"mass_scale": 1.2, "payload_kg": 0.3, "payload_link": "tool0"}
    assert perturb_urdf(path, **kwargs) == perturb_urdf(xml, **kwargs)
    assert perturb_urdf(Path(path), **kwargs) == perturb_urdf(xml, **kwargs)


def test_no_edit_is_identity(ur5):
    """Default arguments leave every body's inertia exactly as it was."""
    xml, _, _ = ur5
    before = pin.buildModelFromXML(xml)
    after = pin.buildModelFromXML(perturb_urdf(xml))
    for i0, i1 in zip(before.inertias, after.inertias, strict=True):
        assert i0 == i1


def test_unknown_payload_link_lists_links():
    """An unknown payload_link raises UrdfError listing the links."""
    with pytest.raises(
        UrdfError, match=re.escape("unknown payload_link 'hand'; the links are: base_link, link1,")
    ):
        perturb_urdf(TWO_LINK_URDF, payload_kg=1.0, payload_link="hand")


def test_payload_needs_a_link():
    """A positive payload without payload_link is refused."""
    with pytest.raises(UrdfError, match="payload_kg > 0 needs a payload_link"):
        perturb_urdf(TWO_LINK_URDF, payload_kg=1.0)


@pytest.mark.parametrize("payload", [-0.1, float("nan"), float("inf")])
def test_bad_payload_mass(payload):
    """A negative or non-finite payload mass is refused."""
    with pytest.raises(UrdfError, match="payload_kg must be a finite mass >= 0 kg"):
        perturb_urdf(TWO_LINK_URDF, payload_kg=payload, payload_link="tip")


@pytest.mark.parametrize("scale", [0.0, -1.0, float("nan"), 1e300, 1e-300, "2", None])
def test_bad_mass_scale(scale):
    """A mass_scale outside [1e-6, 1e6] (or not a number) is refused."""
    with pytest.raises(UrdfError, match="mass_scale must be a number from 1e-06 to 1e"):
        perturb_urdf(TWO_LINK_URDF, mass_scale=scale)


def test_bad_payload_offset_shape():
    """A payload offset without three components raises DimensionError with both shapes."""
    with pytest.raises(
        DimensionError, match=re.escape("payload_xyz must have shape (3,), got (2,)")
    ):
        perturb_urdf(TWO_LINK_URDF, payload_kg=0.1, payload_link="tip", payload_xyz=(0.1, 0.2))


def test_invalid_input_urdf_is_reported():
    """A broken input URDF fails with the validator's message, not inside the edit."""
    with pytest.raises(UrdfError, match="<string>: joint 'j' is revolute but has no <limit"):
        perturb_urdf(
            '<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
            '<parent link="a"/><child link="b"/></joint></robot>'
        )
    with pytest.raises(UrdfError, match="file not found"):
        perturb_urdf("missing.urdf")
