"""Jupyter display of results: the run figure as PNG, and as HTML the figure followed by the
3-D replay page in an ``<iframe srcdoc>`` (self-contained, no network; front ends that strip
iframes from untrusted output show the figure only). Registered with
:mod:`gyroavoid.simulation.display` on import."""
from __future__ import annotations

import base64
import html
import io

from ..simulation.display import register_renderers

__all__ = ["result_png", "result_html", "REPLAY_HEIGHT"]

REPLAY_HEIGHT = 620     # px, height of the replay frame in a notebook


def result_png(result, dpi: int = 80) -> bytes:
    """The run figure (:func:`~gyroavoid.visualization.figure.run_figure`) as PNG bytes."""
    from .figure import run_figure

    buf = io.BytesIO()
    run_figure(result).savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def result_html(result, replay: bool = True) -> str:
    """The figure as an inline image and, when ``replay``, the replay page in an iframe."""
    png = base64.b64encode(result_png(result)).decode("ascii")
    out = f'<div class="gyroavoid-result"><img alt="run figure" style="max-width:100%" src="data:image/png;base64,{png}">'
    if replay:
        try:
            from .replay import replay_html
            page = replay_html(result)
        except ImportError:     # plotly missing: the figure only
            page = None
        if page is not None:
            out += (f'<iframe title="3-D replay" style="width:100%;height:{REPLAY_HEIGHT}px;border:0" '
                    f'srcdoc="{html.escape(page, quote=True)}"></iframe>')
    return out + "</div>"


register_renderers(png=result_png, html=result_html)
