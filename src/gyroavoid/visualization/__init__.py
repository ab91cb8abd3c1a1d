"""Visualisation: the per-run figure (matplotlib, headless) and shape meshes shared with
the interactive views."""
from .figure import run_figure, save_run_figure
from .meshes import Mesh, shape_mesh, sphere_wireframe

__all__ = ["run_figure", "save_run_figure", "Mesh", "shape_mesh", "sphere_wireframe"]
