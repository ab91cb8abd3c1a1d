"""The example notebook runs top to bottom, and results display inline (figure and replay)."""
from __future__ import annotations

import base64
from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "quickstart.ipynb"


def _need(name):
    """The module, or a skip (a failure under CI, which installs the test extra)."""
    import importlib
    import os

    try:
        return importlib.import_module(name)
    except ImportError:
        msg = f"{name} is not installed (pip install '.[test]': nbformat, nbclient, ipykernel)"
        if os.environ.get("CI"):
            pytest.fail(msg, pytrace=False)
        pytest.skip(msg)


def test_example_notebook_executes_and_displays_the_result(tmp_path):
    nbformat, nbclient = _need("nbformat"), _need("nbclient")
    _need("ipykernel")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbclient.NotebookClient(nb, timeout=900, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    code = [c for c in nb.cells if c.cell_type == "code"]
    errors = [o for c in code for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors, errors
    shown = [o for o in code[1]["outputs"] if o.get("output_type") == "execute_result"]
    assert shown, code[1]["outputs"]
    data = shown[0]["data"]
    png = base64.b64decode(data["image/png"])
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    page = data["text/html"]
    assert "<img" in page and "<iframe" in page and "srcdoc=" in page
    assert "min clearance" in "".join(o.get("text", "") for o in code[2]["outputs"])


def test_results_have_rich_reprs(tmp_path):
    from _viz_helpers import box_scene_run

    r = box_scene_run()
    png = r._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image
    import io
    w, h = Image.open(io.BytesIO(png)).size
    assert (w, h) == (1080, 640)          # FIGSIZE 13.5 x 8 in at 80 dpi
    assert "<iframe" in r._repr_html_()
    assert repr(r) == "<SimulationResult 'lonely': 1 vehicle(s), 101 samples>"
