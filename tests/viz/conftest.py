"""Fixtures of the viz tests (the shared plain helpers are in ``helpers.py``)."""

from __future__ import annotations

import numpy as np
import pytest

from rtdic import viz
from tests.viz.helpers import meshcat_server, read_image, screenshot


@pytest.fixture(scope="module")
def empty_scene_png(tmp_path_factory: pytest.TempPathFactory):
    """Screenshot maker of an empty meshcat scene (background, grid) from a camera preset."""
    folder = tmp_path_factory.mktemp("empty")

    def make(view: viz.View) -> np.ndarray:
        vis = meshcat_server()
        try:
            html = viz.html.with_view(vis.static_html(), view)
        finally:
            viz.close_visualizer(vis)
        (folder / "empty.html").write_text(html)
        screenshot(folder / "empty.html", folder / "empty.png")
        return read_image(folder / "empty.png")

    return make
