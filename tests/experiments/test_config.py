"""Tests of the YAML reader: strict YAML, errors naming the key, --set overrides."""

import re
import shutil
from pathlib import Path

import pytest
import yaml

from rtdic.errors import ConfigError, RtdicError
from rtdic.experiments.config.document import apply_overrides, read_experiment_file
from rtdic.experiments.config.reader import Section, check_vector
from rtdic.experiments.config.schema import SECTIONS
from rtdic.experiments.experiment import load_experiment
from tests.helpers import PAPER_CONTACT, ROOT, STA, TWO_LINK_URDF, two_link_experiment

TOP_KEYS = SECTIONS[""].names()


def write(tmp_path, doc, name="exp.yaml"):
    """Write ``doc`` as YAML into ``tmp_path`` and return the file."""
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def load_with(tmp_path, edit):
    """Load the two-link experiment after ``edit(doc)`` has modified a fresh copy of it."""
    doc = two_link_experiment()
    edit(doc)
    return load_experiment(write(tmp_path, doc))


def test_base_document_is_valid(tmp_path):
    """The document the error tests start from loads without error."""
    exp = load_with(tmp_path, lambda d: None)
    assert list(exp.controllers) == ["proposed", "tdic", "impedance"]


# ----------------------------------------------------------------------------- unknown keys
def test_unknown_top_level_key_suggests_the_closest_key(tmp_path):
    """A misspelt top-level key names the key and the closest valid one."""
    with pytest.raises(ConfigError) as info:
        load_with(tmp_path, lambda d: d.update(durration=2.0))
    assert str(info.value) == (
        f"durration: unknown key; did you mean 'duration'? (valid keys: {', '.join(TOP_KEYS)})"
    )
    assert info.value.key == "durration"


def test_unknown_nested_key_suggests_the_closest_key(tmp_path):
    """A misspelt key inside a section is reported with its dotted path and a suggestion."""
    with pytest.raises(
        ConfigError,
        match=r"^impedance\.Km: unknown key; did you mean 'K_m'\? \(valid keys: M_m, D_m, K_m, "
        r"bandwidth_hz, damping_ratio\)$",
    ):
        load_with(tmp_path, lambda d: d["impedance"].update(Km=60))
    with pytest.raises(
        ConfigError, match=r"^plant\.dtt: unknown key; did you mean 'dt'\? \(valid keys: dt, "
    ):
        load_with(tmp_path, lambda d: d["plant"].update(dtt=0.001))


def test_unknown_controller_key_names_the_controller_by_name(tmp_path):
    """A misspelt controller key is reported as controllers[i].key with the valid keys."""
    with pytest.raises(ConfigError) as info:
        load_with(tmp_path, lambda d: d["controllers"][1].update(gama1=10))
    assert str(info.value) == (
        "controllers[tdic].gama1: unknown key; did you mean 'gamma1'? (valid keys: name, type, "
        "period, nullspace, backend, delay, m_bar, gamma1, gamma2, estimator)"
    )


def test_key_of_another_controller_type_is_unknown(tmp_path):
    """``sta`` on a tdic controller is an unknown key (only rtdic has a robust term)."""
    with pytest.raises(ConfigError, match=r"^controllers\[tdic\]\.sta: unknown key"):
        load_with(tmp_path, lambda d: d["controllers"][1].update(sta=STA))


def test_unknown_key_without_a_close_match_lists_the_valid_keys(tmp_path):
    """With no plausible match the message gives only the valid keys."""
    with pytest.raises(ConfigError, match=r"^impedance\.zzz: unknown key \(valid keys: M_m, "):
        load_with(tmp_path, lambda d: d["impedance"].update(zzz=1))


def test_unknown_choice_suggests_the_closest_choice(tmp_path):
    """A misspelt controller type names the valid types and the closest one."""
    with pytest.raises(
        ConfigError,
        match=r"^controllers\[tdic\]\.type: 'tdc' is not one of rtdic, tdic, impedance; "
        r"did you mean 'tdic'\?$",
    ):
        load_with(tmp_path, lambda d: d["controllers"][1].update(type="tdc"))


# ----------------------------------------------------------------------------- types and shapes
@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.update(duration="ten"), "duration: must be a number, got str 'ten'"),
        (lambda d: d.update(duration=True), "duration: must be a number, got bool True"),
        (lambda d: d.update(duration=-1), "duration: must be > 0, got -1"),
        (lambda d: d.update(robot=[1, 2]), "robot: must be a mapping, got list [1, 2]"),
        (lambda d: d["plant"].update(seed=1.5), "plant.seed: must be an integer, got float"),
        (lambda d: d["plant"].update(integrator=4), "plant.integrator: must be a string, got int"),
        (lambda d: d["environment"].update(unilateral="yes"),
         "environment.unilateral: must be true or false, got 'yes'"),
        (lambda d: d["impedance"].update(K_m="sixty"),
         "impedance.K_m: must be a number or a list of 2 numbers, got str 'sixty'"),
        (lambda d: d["impedance"].update(K_m=[60, "x"]),
         "impedance.K_m[1]: must be a number, got str 'x'"),
        (lambda d: d["impedance"].update(K_m=[60, -1]), "impedance.K_m[1]: must be > 0, got -1"),
        (lambda d: d["controllers"][0]["sta"].update(gamma01=-1),
         "controllers[proposed].sta.gamma01: must be >= 0, got -1"),
        (lambda d: d.update(controllers=[]),
         "controllers: must be a non-empty list of controllers"),
        (lambda d: d["controllers"].__setitem__(2, "impedance"),
         "controllers[2]: must be a mapping with at least 'name' and 'type'"),
        (lambda d: d.pop("duration"), "duration: is required"),
        (lambda d: d["controllers"][0].pop("sta"), "controllers[proposed].sta: is required"),
    ],
)
def test_wrong_types_are_errors_naming_the_key(tmp_path, edit, message):
    """Each wrong type or value is a ConfigError whose message names the key."""
    with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
        load_with(tmp_path, edit)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["impedance"].update(K_m=[60, 60, 60]),
         "impedance.K_m: must have 2 entries (one per axis), got 3"),
        (lambda d: d["robot"].update(gravity=[0, -9.8]),
         "robot.gravity: must have 3 entries (one per axis), got 2"),
        (lambda d: d["trajectory"].update(value=[0.3]),
         "trajectory.value: must have 2 entries (one per axis), got 1"),
        (lambda d: d["environment"].update(stiffness=[50, 50, 50]),
         "environment.stiffness: must have 2 entries (one per axis), got 3"),
        (lambda d: d["controllers"][1].update(m_bar=[0.5, 0.5, 0.5]),
         "controllers[tdic].m_bar: must have 2 entries (one per axis), got 3"),
        (lambda d: d["controllers"][1].update(gamma1=[10, 10, 10], gamma2=10),
         "controllers[tdic].gamma1: must have 2 entries (one per axis), got 3"),
        (lambda d: d.update(disturbance={"type": "sine", "amplitude": 1, "omega": [1, 2, 3]}),
         "disturbance.omega: must have 2 entries (one per axis), got 3"),
    ],
)
def test_wrong_vector_lengths_are_errors_naming_the_key(tmp_path, edit, message):
    """A vector with the wrong number of entries names the key, expected and actual length."""
    with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
        load_with(tmp_path, edit)


def test_scalars_broadcast_to_every_axis(tmp_path):
    """A scalar where a vector is expected applies to every axis."""
    exp = load_with(tmp_path, lambda d: None)
    assert exp.resolved["impedance"]["K_m"] == [60.0, 60.0]
    assert exp.resolved["environment"]["stiffness"] == [50.0, 50.0]
    assert exp.resolved["controllers"][1]["m_bar"] == [0.5, 0.5]


# ----------------------------------------------------------------------------- timing
def test_delay_not_a_multiple_of_the_period_is_an_error(tmp_path):
    """A TDE delay of 1.3 periods is refused, naming the key and the nearest valid delay."""
    with pytest.raises(
        ConfigError,
        match=r"^controllers\[proposed\]\.delay: delay 0\.0013 s is not a whole multiple of the "
        r"period 0\.001 s \(nearest: 0\.001 s\)$",
    ):
        load_with(tmp_path, lambda d: d["controllers"][0].update(delay=0.0013))


def test_delay_shorter_than_the_period_is_an_error(tmp_path):
    """A delay below one period is refused (h is at least one sample)."""
    with pytest.raises(
        ConfigError, match=r"^controllers\[tdic\]\.delay: delay 0\.0005 s is not a whole multiple"
    ):
        load_with(tmp_path, lambda d: d["controllers"][1].update(delay=0.0005))


def test_delay_of_whole_periods_is_accepted(tmp_path):
    """A delay of 5 periods gives delay_steps = 5."""
    exp = load_with(tmp_path, lambda d: d["controllers"][1].update(delay=0.005))
    assert exp.controller_info["tdic"]["delay_steps"] == 5


def test_plant_step_larger_than_the_control_period_is_an_error(tmp_path):
    """plant.dt > period is refused, naming the controller's period key and both values."""
    with pytest.raises(ConfigError) as info:
        load_with(tmp_path, lambda d: d["plant"].update(dt=0.002))
    assert info.value.key == "controllers[proposed].period"
    assert str(info.value) == (
        "controllers[proposed].period: the plant step plant.dt = 0.002 s is larger than the "
        "control period 0.001 s; the plant must step at least once per control sample"
    )


def test_period_not_a_multiple_of_the_plant_step_is_an_error(tmp_path):
    """A period of 1.5 plant steps is refused (torque is held over whole steps)."""
    with pytest.raises(
        ConfigError,
        match=r"^controllers\[impedance\]\.period: 0\.0015 s is not a whole multiple of "
        r"plant\.dt = 0\.001 s \(torque is held over whole plant steps\)$",
    ):
        load_with(tmp_path, lambda d: d["controllers"][2].update(period=0.0015))


def test_gamma1_without_gamma2_is_an_error(tmp_path):
    """Giving only one of gamma1, gamma2 is refused."""
    with pytest.raises(
        ConfigError,
        match=r"^controllers\[tdic\]: give both gamma1 and gamma2, or neither \(then they are "
        r"factored from the impedance\)$",
    ):
        load_with(tmp_path, lambda d: d["controllers"][1].update(gamma1=10))


def test_underdamped_impedance_cannot_be_factored(tmp_path):
    """Omitted gammas with D_m² < 4 K_m M_m is an error that says why."""
    with pytest.raises(
        ConfigError,
        match=r"^controllers\[proposed\]\.gamma1: cannot factor gamma1, gamma2 from the impedance: "
        r"K_d\^2 < 4 K_p on axes \[0, 1\]",
    ):
        load_with(tmp_path, lambda d: d["impedance"].update(D_m=10))


def test_duplicate_controller_names_are_an_error(tmp_path):
    """Two controllers with the same name are refused."""
    with pytest.raises(
        ConfigError, match=r"^controllers\[1\]\.name: duplicate controller name 'proposed'$"
    ):
        load_with(tmp_path, lambda d: d["controllers"][1].update(name="proposed"))


def test_metrics_window_must_start_before_the_end(tmp_path):
    """metrics.steady_from >= duration is refused."""
    with pytest.raises(
        ConfigError, match=r"^metrics\.steady_from: must be < duration \(1\.0 s\)$"
    ):
        load_with(tmp_path, lambda d: d.update(metrics={"steady_from": 1.0}))


def test_robot_needs_exactly_one_source(tmp_path):
    """Both urdf and example (or neither) is refused."""
    with pytest.raises(
        ConfigError, match=r"^robot: give exactly one of 'urdf' \(a file\) or 'example'"
    ):
        load_with(tmp_path, lambda d: d["robot"].update(example="panda"))


def test_invalid_wall_direction_is_a_config_error(tmp_path):
    """environment.direction: 0.5 is a ConfigError naming the key, as load_experiment documents."""
    with pytest.raises(ConfigError) as info:
        load_with(tmp_path, lambda d: d["environment"].update(direction=0.5))
    assert info.value.key == "environment.direction"


def test_scientific_notation_without_a_dot_is_a_number(tmp_path):
    """``dt: 5e-4`` in a file is read as 0.0005 s, like ``dt: 0.0005``."""
    text = write(tmp_path, two_link_experiment()).read_text().replace("dt: 0.001", "dt: 5e-4")
    path = tmp_path / "sci.yaml"
    path.write_text(text)
    assert load_experiment(path).plant.settings.dt == 0.0005


def test_config_error_carries_key_and_message():
    """ConfigError is a ValueError and an RtdicError with ``key`` and ``message``."""
    err = ConfigError("plant.dt", "must be > 0")
    assert isinstance(err, ValueError) and isinstance(err, RtdicError)
    assert (err.key, err.message, str(err)) == ("plant.dt", "must be > 0", "plant.dt: must be > 0")


# ----------------------------------------------------------------------------- files and paths
def test_relative_urdf_resolves_against_the_config_folder(tmp_path, monkeypatch):
    """A relative robot.urdf is found next to the YAML file, whatever the working directory."""
    folder = tmp_path / "study"
    (folder / "robots").mkdir(parents=True)
    shutil.copy(TWO_LINK_URDF, folder / "robots" / "arm.urdf")
    doc = two_link_experiment()
    doc["robot"]["urdf"] = "robots/arm.urdf"
    path = write(folder, doc)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    exp = load_experiment(Path("..") / "study" / "exp.yaml")
    assert exp.resolved["robot"]["urdf"] == str((folder / "robots" / "arm.urdf").resolve())
    assert exp.source == path.resolve()


def test_bundled_config_resolves_its_parent_relative_urdf(tmp_path, monkeypatch):
    """configs/paper_contact.yaml's ``../robots/...`` path works from any directory."""
    monkeypatch.chdir(tmp_path)
    exp = load_experiment(PAPER_CONTACT)
    assert exp.resolved["robot"]["urdf"] == str(TWO_LINK_URDF.resolve())


def test_missing_relative_urdf_names_the_resolved_path(tmp_path, monkeypatch):
    """A missing URDF is reported with the path resolved against the config folder."""
    doc = two_link_experiment()
    doc["robot"]["urdf"] = "nope.urdf"
    path = write(tmp_path, doc)
    monkeypatch.chdir(ROOT)
    expected = f"robot.urdf: file not found: {(tmp_path / 'nope.urdf').resolve()}"
    with pytest.raises(ConfigError, match=f"^{re.escape(expected)}$"):
        load_experiment(path)


def test_missing_file_invalid_yaml_and_non_mapping(tmp_path):
    """A missing file, a YAML syntax error (with its line) and a list document are errors."""
    with pytest.raises(ConfigError, match=r"^experiment file not found: .*absent\.yaml$"):
        read_experiment_file(tmp_path / "absent.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nduration: [1,\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: invalid YAML \(line \d+, column \d+\): "):
        read_experiment_file(bad)
    listed = tmp_path / "list.yaml"
    listed.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match=r"list\.yaml: the document must be a mapping"):
        read_experiment_file(listed)


# ----------------------------------------------------------------------------- overrides
def raw_doc():
    """A small raw document with a named list."""
    return {"duration": 10.0, "plant": {"dt": 0.0005},
            "controllers": [{"name": "proposed", "period": 0.005},
                            {"name": "tdic", "period": 0.005},
                            {"name": "impedance", "period": 0.005}]}


def test_override_by_name():
    """``controllers.proposed.period=0.001`` changes only that controller."""
    doc = apply_overrides(raw_doc(), ["controllers.proposed.period=0.001"])
    assert [c["period"] for c in doc["controllers"]] == [0.001, 0.005, 0.005]


def test_override_by_index_and_negative_index():
    """List items are addressed by index, negative indices from the end."""
    doc = apply_overrides(raw_doc(), ["controllers.1.period=0.002", "controllers.-1.period=0.01"])
    assert [c["period"] for c in doc["controllers"]] == [0.005, 0.002, 0.01]


def test_override_wildcard_sets_every_item():
    """``*`` sets the key in every item of a list."""
    doc = apply_overrides(raw_doc(), ["controllers.*.period=0.001"])
    assert [c["period"] for c in doc["controllers"]] == [0.001] * 3


def test_override_values_are_yaml_and_missing_mappings_are_created():
    """Values are parsed as YAML (numbers, lists, mappings); missing sections are created."""
    doc = apply_overrides(raw_doc(), [
        "duration=2", "controllers.tdic.m_bar=[0.5, 0.4]", "metrics.steady_from=1.0",
        "disturbance={type: none}", "name=demo",
    ])
    assert doc["duration"] == 2 and doc["name"] == "demo"
    assert doc["controllers"][1]["m_bar"] == [0.5, 0.4]
    assert doc["metrics"] == {"steady_from": 1.0}
    assert doc["disturbance"] == {"type": "none"}


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("duration", "--set: expected key.path=value, got 'duration'"),
        ("=1", "--set: empty key in '=1'"),
        ("controllers.pid.period=1",
         "controllers.pid: no item named 'pid'; items are ['proposed', 'tdic', 'impedance']"),
        ("controllers.3.period=1", "controllers.3: index 3 out of range (list of 3)"),
        ("controllers.-4.period=1", "controllers.-4: index -4 out of range (list of 3)"),
        ("duration.value=1", "duration.value: cannot set a key inside a float"),
    ],
)
def test_override_errors(item, message):
    """Malformed overrides and paths that do not exist are errors naming the path."""
    with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
        apply_overrides(raw_doc(), [item])


def test_override_with_unparsable_value():
    """A value that is not valid YAML is an error naming the key."""
    with pytest.raises(ConfigError, match=r"^--set: cannot parse value of 'duration': "):
        apply_overrides(raw_doc(), ["duration=[1,"])


def test_overrides_are_validated_like_the_file(tmp_path):
    """An override is applied before validation: a misspelt key gets the same suggestion."""
    path = write(tmp_path, two_link_experiment())
    exp = load_experiment(path, ["controllers.proposed.period=0.002",
                                 "controllers.proposed.delay=0.006", "controllers.1.delay=0.004"])
    assert exp.controllers["proposed"].period == 0.002
    assert exp.controller_info["proposed"]["delay_steps"] == 3
    assert exp.controller_info["tdic"]["delay_steps"] == 4
    with pytest.raises(ConfigError, match=r"^plant\.dtt: unknown key; did you mean 'dt'\?"):
        load_experiment(path, ["plant.dtt=0.001"])
    with pytest.raises(ConfigError, match=r"^controllers\[impedance\]\.delay: unknown key"):
        load_experiment(path, ["controllers.*.delay=0.001"])


def test_overrides_do_not_change_the_file(tmp_path):
    """Loading with overrides leaves the YAML file as it was."""
    path = write(tmp_path, two_link_experiment())
    before = path.read_text()
    load_experiment(path, ["duration=0.5"])
    assert path.read_text() == before


# ----------------------------------------------------------------------------- Section
def test_section_records_defaults_in_resolved():
    """Values read with the schema's default appear in ``resolved``; given values are kept."""
    sec = Section({"dt": 1}, "plant", "plant")
    assert sec.number("dt") == 1.0
    assert sec.string("integrator") == "rk4"
    assert sec.resolved == {"dt": 1, "integrator": "rk4"}


def test_check_vector_broadcasts_and_refuses_non_finite():
    """A scalar broadcasts; booleans and infinities are refused with the entry's key."""
    assert check_vector(2, 3, "k") == [2.0, 2.0, 2.0]
    with pytest.raises(ConfigError, match=r"^k\[1\]: must be a number, got bool True$"):
        check_vector([1, True], 2, "k")
    with pytest.raises(ConfigError, match=r"^k\[0\]: must be finite, got inf$"):
        check_vector([float("inf"), 1], 2, "k")
