"""The HTML replay draws the bodies of an environment scene (issue 15)."""

import numpy as np

from rtdic.viz.motion import _walls


def test_replay_draws_the_scene_bodies():
    """The replay places each scene body (full extents) relative to the initial tool point."""
    env = {"type": "scene", "bodies": [
        {"name": "table", "shape": "box", "size": [0.3, 0.2, 0.02], "position": [0, 0, -0.03]},
        {"name": "floor", "shape": "plane", "size": [1, 1, 0], "position": [0, 0, -0.5],
         "relative": False}]}
    ee = np.array([[0.3, 0.0, 0.5], [0.31, 0.0, 0.49]])
    sizes, poses = _walls(env, np.zeros((2, 3)), [0, 1, 2], ee, 0.4)
    table, floor = (k for k in sizes)
    assert np.allclose(sizes[table], [0.6, 0.4, 0.04])
    assert np.allclose(poses[table][1][:3, 3], [0.3, 0.0, 0.47])
    assert poses[floor][0][2, 3] < -0.5
