"""Visualisation: the per-run figure (matplotlib, headless), animations (MP4/GIF), the
interactive replay page (plotly), and shape meshes shared by all of them.

``animation`` and ``replay`` are imported on use (they need imageio-ffmpeg and plotly)."""
from . import notebook as _notebook  # noqa: F401  (registers the notebook display of results)
from .figure import run_figure, save_run_figure
from .meshes import Mesh, shape_mesh, sphere_wireframe

__all__ = ["run_figure", "save_run_figure", "Mesh", "shape_mesh", "sphere_wireframe"]
