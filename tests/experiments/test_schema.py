"""The schema of experiment files: the key reference is generated from it and cannot drift."""

import dataclasses
import inspect
import math

import pytest

from rtdic.controllers import NullSpaceGains, StaGains
from rtdic.controllers.registry import CONTROLLER_TYPES
from rtdic.experiments.config import reader as section
from rtdic.experiments.config.reader import SchemaError, Section
from rtdic.experiments.config.reference import render_reference
from rtdic.experiments.config.schema import REQUIRED, SECTIONS, Computed
from rtdic.experiments.experiment import load_experiment
from rtdic.sim.plant import PlantSettings
from tests.helpers import CONFIGS, ROOT

#: Overrides of bundled configs that reach the keys no bundled config reads.
VARIANTS = [
    ("paper_contact.yaml", []),
    ("paper_contact.yaml", [
        "controllers.proposed.estimator={type: velocity_difference, cutoff_hz: 200}",
        "controllers.tdic.m_bar={fraction: 0.3}"]),
    ("paper_free.yaml", ["trajectory={type: constant, value: [0.3, 0.5]}",
                         "impedance={M_m: 1, bandwidth_hz: 2, damping_ratio: 0.9}"]),
    ("panda_wall.yaml", ["trajectory.orientation={rpy: [3.141592653589793, 0.0, 0.0]}"]),
    ("paper_contact.yaml", ["plant.engine=mujoco"]),
    ("panda_table.yaml", ["environment.tool={shape: capsule, radius: 0.01, length: 0.02}",
                          "environment.bodies=[{name: floor, shape: plane, size: [0.5, 0.5, 0], "
                          "position: [0, 0, -0.02], rpy: [0, 0, 0], relative: true}]",
                          "environment.solimp=[0.9, 0.95, 0.001, 0.5, 2]"]),
    ("paper_contact.yaml", ["uncertainty={delay_periods: {dist: normal, mean: 2, std: 0.5}, "
                            "mass_scale: {low: 0.9, high: 1.1}, wall_offset: {dist: normal, "
                            "mean: 0, std: 0.01, low: -0.02, high: 0.02}}"]),
]


@pytest.fixture(scope="module")
def keys_read():
    """Every (section spec, key) the loader reads for all bundled configs and VARIANTS."""
    seen: set[tuple[str, str]] = set()
    original = Section.raw

    def recording(self, key, default=section._MISSING, *, kind="raw"):
        seen.add((self.spec.name, key))
        return original(self, key, default, kind=kind)

    mp = pytest.MonkeyPatch()
    mp.setattr(Section, "raw", recording)
    try:
        for path in sorted(CONFIGS.glob("*.yaml")):
            load_experiment(path)
        for name, overrides in VARIANTS:
            load_experiment(CONFIGS / name, overrides)
    finally:
        mp.undo()
    return seen


def test_committed_reference_is_the_rendered_schema():
    """``docs/config.md`` is exactly what the schema renders (regenerate it if this fails)."""
    committed = (ROOT / "docs" / "config.md").read_text(encoding="utf-8")
    assert committed == render_reference(), (
        "docs/config.md is stale: python -m rtdic.experiments.config.reference > docs/config.md")


def test_loader_reads_every_declared_key(keys_read):
    """No key of the reference is dead: the loader reads each one for some bundled config."""
    declared = {(s.name, k.name) for s in SECTIONS.values() for k in s.keys}
    assert declared - keys_read == set()


def test_every_nested_section_is_declared_and_reached():
    """Each mapping key names an existing section spec, and each spec but the top is named."""
    named = {k.section for s in SECTIONS.values() for k in s.keys if k.section}
    assert named <= set(SECTIONS)
    assert set(SECTIONS) - named == {"", "controllers[]"}


def test_reading_an_undeclared_key_is_a_programming_error():
    """The loader cannot read a key, or a kind of a key, that the schema does not declare."""
    sec = Section({}, "plant", "plant")
    with pytest.raises(SchemaError, match="'plant.dtt' as number"):
        sec.number("dtt")
    with pytest.raises(SchemaError, match="'plant.dt' as vector"):
        sec.vector("dt", 2)
    with pytest.raises(SchemaError, match="the schema gives the default"):
        sec.number("dt", 0.001)


def test_schema_defaults_are_the_python_api_defaults():
    """Defaults of the YAML equal the dataclass defaults of the Python API they build."""
    plant = {k.name: k.default for k in SECTIONS["plant"].keys}
    for f in dataclasses.fields(PlantSettings):
        yaml_default = plant[f.name]
        if yaml_default == "auto" and f.default is None:  # friction_velocity: auto is None
            yaml_default = None
        assert yaml_default == f.default, f.name
    sta = {k.name: k.default for k in SECTIONS["controllers[].sta"].keys}
    assert sta["epsilon"] == StaGains.__dataclass_fields__["epsilon"].default
    assert sta["discretization"] == StaGains.__dataclass_fields__["discretization"].default
    ns = {k.name: k.default for k in SECTIONS["controllers[].nullspace"].keys}
    auto = inspect.signature(NullSpaceGains.auto).parameters
    for key in ("bandwidth_hz", "damping_ratio", "max_sag"):
        assert ns[key] == auto[key].default, key


def test_controller_keys_follow_the_registry():
    """Every registered controller type accepts ``name`` and ``type``; ``sta`` only ``rtdic``."""
    spec = SECTIONS["controllers[]"]
    for kind in CONTROLLER_TYPES:
        assert {"name", "type", "period"} <= set(spec.names(kind))
    assert [t for t in CONTROLLER_TYPES if "sta" in spec.names(t)] == ["rtdic"]
    assert "m_bar" not in spec.names("impedance")


@pytest.mark.parametrize("spec", list(SECTIONS.values()), ids=lambda s: s.name or "top")
def test_every_key_is_documented(spec):
    """Each key has a meaning, a default (or says it is required) and consistent bounds."""
    for k in spec.keys:
        assert k.doc and not k.doc.endswith("."), (spec.name, k.name)
        assert k.default is REQUIRED or isinstance(k.default, Computed) or k.default is None \
            or not (k.positive and isinstance(k.default, float) and not k.default > 0)
        if isinstance(k.default, float):
            assert math.isfinite(k.default)
        if k.choices and isinstance(k.default, str) and k.default:
            assert k.default in k.choices, (spec.name, k.name)


def test_reference_names_every_environment_and_controller_type():
    """The reference lists ``spring_wall``, ``plane_wall`` and each controller type."""
    page = render_reference()
    for word in ("spring_wall", "plane_wall", *CONTROLLER_TYPES):
        assert f"`{word}`" in page
