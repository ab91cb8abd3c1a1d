"""Notebook display of results (``_repr_png_`` / ``_repr_html_``) without an upward import.

The simulation layer does not import the visualisation layer. :class:`RichDisplay` asks the
renderers registered here; ``gyroavoid.visualization`` registers its own when it is
imported, and when nothing is registered yet the first display looks the visualisation
package up by name (the one place where a lower layer finds a higher one, at display time
only, the way IPython finds a formatter). Without matplotlib/plotly, results display as text.
"""
from __future__ import annotations

import importlib
from collections.abc import Callable

__all__ = ["RichDisplay", "register_renderers"]

_RENDERERS: dict[str, Callable] = {}


def register_renderers(*, png: Callable | None = None, html: Callable | None = None) -> None:
    """Set the functions that turn a result into PNG bytes / an HTML string."""
    if png is not None:
        _RENDERERS["png"] = png
    if html is not None:
        _RENDERERS["html"] = html


def _renderer(kind: str):
    if kind not in _RENDERERS:
        try:
            importlib.import_module("gyroavoid.visualization.notebook")
        except ImportError:
            return None
    return _RENDERERS.get(kind)


class RichDisplay:
    """Mixin: a result shows its figure (PNG) and its figure with the 3-D replay (HTML) in Jupyter."""

    def _repr_png_(self):
        f = _renderer("png")
        return None if f is None else f(self)

    def _repr_html_(self):
        f = _renderer("html")
        return None if f is None else f(self)
