"""Loading a URDF costs time linear in its links; degrees of freedom are bounded (issue 20)."""

from __future__ import annotations

import time

import pytest

import rtdic
from rtdic.errors import RtdicError
from rtdic.model.robot import MAX_DOF


def chain(n: int, moving: int) -> str:
    """A chain of ``n`` links of 0.1 kg: the first ``moving`` joints revolute, the rest fixed."""
    parts = ['<?xml version="1.0"?>', '<robot name="chain">', '<link name="base"/>']
    for i in range(n):
        parent = "base" if i == 0 else f"l{i - 1}"
        kind = "revolute" if i < moving else "fixed"
        parts += [f'<link name="l{i}"><inertial><origin xyz="0 0 0.05"/><mass value="0.1"/>'
                  '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>'
                  '</inertial></link>',
                  f'<joint name="j{i}" type="{kind}"><parent link="{parent}"/>'
                  f'<child link="l{i}"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>'
                  '<limit lower="-3" upper="3" effort="10" velocity="1"/></joint>']
    return "\n".join([*parts, "</robot>"])


def load_cpu_seconds(path, n: int, repeats: int = 3) -> float:
    """Least CPU time of this process over ``repeats`` loads (another busy core does not count)."""
    best = float("inf")
    for _ in range(repeats):
        start = time.process_time()
        try:
            rtdic.Robot.from_urdf(path, f"l{n - 1}", ["x", "z"])
        except RtdicError:
            pass  # a refusal costs time too, and must be as linear
        best = min(best, time.process_time() - start)
    return best


@pytest.mark.parametrize("moving", ["six", "all"])
def test_load_time_grows_linearly_in_links(tmp_path, moving):
    """1000 links (999 + the base) load in at most 30x the CPU time of 100 links.

    Linear cost gives a ratio of about 10 (the fixed costs of a load make it smaller), a
    quadratic one 100; 30 leaves a factor 3 for timer resolution and caches. With every joint
    revolute the 1000-link chain is refused (more than MAX_DOF) before Pinocchio's Data,
    whose nv³ tensors made a 300-joint chain take 10 s.
    """
    times = {}
    for n in (100, 999):
        path = tmp_path / f"chain{n}.urdf"
        path.write_text(chain(n, 6 if moving == "six" else n))  # 100 = MAX_DOF loads
        times[n] = load_cpu_seconds(path, n)
    assert times[999] / times[100] <= 30, times


def test_more_degrees_of_freedom_than_the_limit_are_refused_at_once(tmp_path):
    """A 300-joint chain is an error naming the limit (it took 10.3 s and 1.8 GB to load)."""
    path = tmp_path / "chain.urdf"
    path.write_text(chain(300, 300))
    start = time.process_time()
    with pytest.raises(RtdicError, match=f"chain: 300 degrees of freedom; rtdic handles at "
                                         f"most {MAX_DOF}"):
        rtdic.Robot.from_urdf(path, "l299", ["x", "z"])
    assert time.process_time() - start < 1.0  # parse, check, build: ~0.05 s; Data was 1.9 s
