"""The key reference of experiment files, rendered from :mod:`rtdic.experiments.config.schema`.

``python -m rtdic.experiments.config.reference > docs/config.md`` regenerates the committed page;
``rtdic keys`` prints it.
"""

from __future__ import annotations

from rtdic.experiments.config.schema import SECTIONS, TYPES_ALL


def _cell(text: str) -> str:
    """Text for a Markdown table cell (``|`` escaped)."""
    return text.replace("|", "\\|")


#: A complete experiment for an arm no bundled config uses, built from this page alone
#: (``tests/experiments/test_new_arm.py`` loads and runs it, and the variants it states).
MINIMAL_EXAMPLE = """\
name: ur10-wall
duration: 4.0
robot:
  example: ur10                  # or  urdf: path/to/arm.urdf  with  ee_frame: tool0
initial:
  q: [0.0, -1.2, 1.4, -1.77, -1.57, 0.0]   # one angle per joint [rad]; or auto
trajectory:
  relative: true                 # offsets from the initial tool point
  offset: [0.0, 0.0, -0.01]      # 1 cm into the wall below the tool  [m]
  amplitude: [0.05, 0.05, 0.0]
  omega: [1.0, 1.0, 0.0]
  phase: [0.0, -1.5707963267948966, 0.0]
environment:
  type: plane_wall
  normal: [0.0, 0.0, 1.0]        # out of the wall, towards the tool
  stiffness: 5000.0              # [N/m]
  location: {type: constant, value: [0.0, 0.0, -0.005], relative: true}
impedance:                       # from a stated bandwidth: K_m = M_m (2 pi f)^2
  M_m: [2, 2, 2, 0.2, 0.2, 0.2]
  bandwidth_hz: 2.0
  damping_ratio: 1.0
controllers:
  - {name: proposed, type: rtdic, m_bar: auto,
     sta: {discretization: implicit, gains: auto}}
  - {name: tdic, type: tdic, m_bar: auto}
  - {name: impedance, type: impedance}
"""


def render_section(name: str) -> str:
    """One section of the reference as Markdown (``rtdic keys SECTION``)."""
    s = SECTIONS[name]
    lines = [f"## `{s.name or 'top level'}`", "", s.doc, ""]
    controller = s.name == "controllers[]"
    head = ["key", "type", "default", "unit", "allowed", *(["for"] if controller else []),
            "meaning"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for k in s.keys:
        cells = [f"`{k.name}`", _cell(k.type_description()), _cell(k.default_description()),
                 _cell(k.unit), k.allowed_description()]
        if controller:
            cells.append(", ".join(k.types) if k.types != TYPES_ALL else "all")
        cells.append(_cell(k.doc))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def render_reference() -> str:
    """The key reference as Markdown (``docs/config.md``), from :data:`SECTIONS`."""
    lines = [
        "# Experiment files: the key reference",
        "",
        "Generated from `rtdic/experiments/config/schema.py`, the schema the loader validates "
        "against (`rtdic keys [SECTION]` prints it; "
        "`python -m rtdic.experiments.config.reference > docs/config.md` regenerates this "
        "page, and a test checks that it is current). "
        "Unknown keys are errors. `key: null` means the key is absent. Lists \"one per task "
        "axis\" take one entry per task coordinate (a single number broadcasts); a unit "
        "`a | b` is for translational | rotational axes (or prismatic | revolute joints).",
        "",
        "## A minimal experiment",
        "",
        "An arm that no bundled config uses, against a plane wall, with every default "
        "computed (`m_bar: auto`, `sta.gains: auto`, the impedance from a bandwidth); "
        "`rtdic check` prints what each default resolved to, `summary.json` records it. "
        "A test loads and runs this file.",
        "",
        "```yaml",
        MINIMAL_EXAMPLE.rstrip("\n"),
        "```",
        "",
    ]
    for name in SECTIONS:
        lines.append(render_section(name))
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover - the regeneration command
    print(render_reference(), end="")
