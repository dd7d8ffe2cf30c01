"""Tests of notebooks/: each executes top to bottom, headless, with no error and no leftovers.

The notebooks run in a fresh ``python3`` kernel (ipykernel, the interpreter running pytest) with
the notebooks folder as working directory, as CI and a reader would run them. Warnings raised in
the kernel do not reach pytest's ``filterwarnings``, so the cells' stderr is checked for them.
Every process the kernel starts carries a marker in its environment: a meshcat server left
running by a notebook is found by that marker, whatever other meshcat servers the machine runs.
"""

import uuid
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from tests.helpers import ROOT

NOTEBOOKS = ROOT / "notebooks"
NAMES = ["01_paper_reproduction.ipynb", "02_bring_your_own_robot.ipynb"]
MARKER = "RTDIC_NOTEBOOK_TEST"
TIMEOUT_S = 600


def _marked_meshcat_processes(tag: str) -> list[str]:
    """Command lines of live meshcat servers whose environment holds ``MARKER=tag``."""
    needle = f"{MARKER}={tag}".encode()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            environ = (entry / "environ").read_bytes()
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            status = (entry / "status").read_text()
        except OSError:  # gone meanwhile, or not ours
            continue
        zombie = any(line.startswith("State:") and "Z" in line for line in status.splitlines())
        server = "meshcat.servers" in cmdline or "meshcat-server" in cmdline
        if needle in environ.split(b"\0") and server and not zombie:
            found.append(f"{entry.name}: {cmdline}")
    return found


@pytest.fixture
def marker(monkeypatch: pytest.MonkeyPatch) -> str:
    """A fresh tag in the environment that the kernel and its children inherit."""
    tag = uuid.uuid4().hex
    monkeypatch.setenv(MARKER, tag)
    return tag


def test_notebooks_are_saved_without_outputs():
    """The committed notebooks hold no outputs or execution counts (CI executes them)."""
    for name in NAMES:
        nb = nbformat.read(NOTEBOOKS / name, as_version=4)
        nbformat.validate(nb)
        for i, cell in enumerate(nb.cells):
            if cell.cell_type == "code":
                assert cell.outputs == [], f"{name}: cell {i} has outputs"
                assert cell.execution_count is None, f"{name}: cell {i} has an execution count"


@pytest.mark.parametrize("name", NAMES)
def test_notebook_executes_headless(name: str, marker: str):
    """Every cell runs without error or warning, and no meshcat server outlives the kernel."""
    can_track = Path("/proc/self/environ").is_file()
    before = _marked_meshcat_processes(marker) if can_track else []
    assert before == []
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    client = NotebookClient(
        nb, timeout=TIMEOUT_S, kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    )
    client.execute()  # raises CellExecutionError, naming the cell, on the first error
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]
    assert errors == []
    stderr = "".join(o.text for c in nb.cells if c.cell_type == "code" for o in c.outputs
                     if o.output_type == "stream" and o.name == "stderr")
    assert "Warning" not in stderr, stderr
    if can_track:
        assert _marked_meshcat_processes(marker) == []


def test_notebooks_take_colours_and_names_from_the_style_module():
    """No notebook defines its own controller colours: they come from the style module."""
    for name in NAMES:
        source = "\n".join(c.source for c in nbformat.read(NOTEBOOKS / name, as_version=4).cells
                           if c.cell_type == "code")
        assert "from rtdic.experiments.plots.style import controller_styles" in source, name
        assert "tab:red" not in source and '"model-based impedance"' not in source, name
