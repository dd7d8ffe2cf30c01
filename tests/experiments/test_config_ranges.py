"""Values of the right type but outside what rtdic can run are ConfigErrors naming the key."""

from __future__ import annotations

import re
import time

import pytest
import yaml

from rtdic.cli import main
from rtdic.errors import ConfigError
from rtdic.experiments import load_experiment
from tests.helpers import CONFIGS, TWO_LINK_URDF, two_link_experiment


def _load(tmp_path, edit):
    doc = two_link_experiment()
    edit(doc)
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return load_experiment(path)


def _set(section, key, value, index=None):
    def edit(doc):
        target = doc[section] if index is None else doc[section][index]
        target[key] = value
    return edit


CASES = [
    ("task-int", _set("robot", "task", 42),
     "robot.task: task must be 'position', 'pose' or a list of axes from ['x', 'y', 'z'], "
     "got int 42"),
    ("task-mapping", _set("robot", "task", {"x": 1}), "robot.task: task must be"),
    ("delay-huge", _set("controllers", "delay", 1e300, 0),
     "controllers[proposed].delay: delay 1e+300 s is more than 100000 periods"),
    ("seed-negative", _set("plant", "seed", -1),
     "plant.seed: must be an integer from 0 to 9223372036854775807, got -1"),
    ("seed-huge", _set("plant", "seed", 2**70), "plant.seed: must be an integer from 0 to"),
    ("seed-float", _set("plant", "seed", 1.5), "plant.seed: must be an integer, got float"),
    ("package-dirs-missing", _set("robot", "package_dirs", ["/no/such/folder"]),
     "robot.package_dirs[0]: folder not found: /no/such/folder"),
    ("package-dirs-file", _set("robot", "package_dirs", [str(TWO_LINK_URDF)]),
     "robot.package_dirs[0]: is not a folder: "),
    ("package-dirs-not-string", _set("robot", "package_dirs", [42]),
     "robot.package_dirs[0]: must be a path (a non-empty string), got 42"),
    ("package-dirs-scalar", _set("robot", "package_dirs", "/tmp"),
     "robot.package_dirs: must be a list of folders"),
    ("urdf-not-string", _set("robot", "urdf", 42),
     "robot.urdf: must be a string, got int"),
    ("urdf-name-too-long", _set("robot", "urdf", "x" * 5000), "robot.urdf: "),
]


@pytest.mark.parametrize(("edit", "message"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_out_of_range_values_are_config_errors(tmp_path, edit, message):
    """Each value is refused at load with the key in the message, quickly and briefly."""
    start = time.perf_counter()
    with pytest.raises(ConfigError, match="^" + re.escape(message)) as info:
        _load(tmp_path, edit)
    assert time.perf_counter() - start < 5.0
    assert len(str(info.value)) < 400


def test_package_dirs_are_for_urdf_robots_only(tmp_path):
    """An example robot resolves its own meshes; a package_dirs beside it is an error."""
    def edit(doc):
        doc["robot"] = {"example": "ur5", "task": "position", "package_dirs": ["/tmp"]}
    with pytest.raises(ConfigError, match=r"^robot\.package_dirs: applies to 'urdf' robots"):
        _load(tmp_path, edit)


def test_seed_at_the_bounds_is_accepted(tmp_path):
    """Seeds 0 and 2**63 - 1 are valid."""
    for seed in (0, 2**63 - 1):
        _load(tmp_path, _set("plant", "seed", seed))


def test_robot_task_defaults_to_pose_as_in_the_python_api(tmp_path):
    """Without robot.task an example arm gets the API's default, the 6-D pose task."""
    import rtdic

    doc = yaml.safe_load((CONFIGS / "ur5_wall.yaml").read_text())
    del doc["robot"]["task"]
    path = tmp_path / "ur5.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    exp = load_experiment(path)
    assert exp.robot.task == rtdic.TaskSpace.from_spec("pose")
    assert exp.resolved["robot"]["task"] == "pose"


def test_payload_errors_use_the_yaml_key(tmp_path):
    """An unknown payload link names plant.payload.link, not the Python argument or <string>."""
    ur5 = CONFIGS / "ur5_wall.yaml"
    with pytest.raises(ConfigError, match=r"^plant\.payload\.link: unknown link 'nolink'; the "
                                          r"links are: base_link, "):
        load_experiment(ur5, ["plant.payload.link=nolink"])


@pytest.mark.parametrize("scale", ["1e300", "1e-300", "1.0e7"])
def test_mass_scale_beyond_a_million_is_a_config_error(scale):
    """Issue 20 traceback 1: plant.mass_scale=1e300 is refused by key, not a LinAlgError."""
    with pytest.raises(ConfigError, match=re.escape("plant.mass_scale: must be from 1e-06 to "
                                                    "1e+06")):
        load_experiment(CONFIGS / "panda_table.yaml", [f"plant.mass_scale={scale}"])
    assert main(["check", str(CONFIGS / "panda_table.yaml"), "--set",
                 f"plant.mass_scale={scale}"]) == 2
