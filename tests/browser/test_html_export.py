"""hw2lib.html_export without a browser: the page's MathJax set-up and widgets drawn from saved state."""

import base64
import io
import re

import matplotlib.pyplot as plt
import nbformat
import numpy as np

from hw2lib.html_export import MATHJAX_CONFIG, STATIC_CLASS, WIDGET_STATE, WIDGET_VIEW, export_html, with_static_widgets


def png_bytes() -> bytes:
    fig, ax = plt.subplots(figsize=(1, 1))
    ax.plot(np.arange(3))
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    return buffer.getvalue()


def explorer_notebook(png: bytes):
    """A notebook as an executed ipywidgets.interactive leaves it: a VBox of two sliders (one left at
    its defaults, which a saved state omits) and an Output holding the figure; the view in the cell,
    the models in the metadata."""
    models = {
        "box": {"model_name": "VBoxModel",
                "state": {"children": ["IPY_MODEL_slider", "IPY_MODEL_points", "IPY_MODEL_out"]}},
        "slider": {"model_name": "FloatSliderModel",
                   "state": {"description": "threshold", "value": 0.02, "min": 0.005, "max": 0.2, "step": 0.005,
                             "readout_format": ".3f"}},
        "points": {"model_name": "IntSliderModel", "state": {"description": "min_points"}},  # at its defaults
        "out": {"model_name": "OutputModel", "state": {"outputs": [
            {"output_type": "display_data", "metadata": {},
             "data": {"image/png": base64.b64encode(png).decode(), "text/plain": "<Figure>"}}]}},
    }
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_markdown_cell(r"$\hat\sigma$ and $$A = N^{-1}A'$$"),
                nbformat.v4.new_code_cell("explorer", outputs=[nbformat.v4.new_output(
                    "execute_result", data={WIDGET_VIEW: {"model_id": "box", "version_major": 2},
                                            "text/plain": "interactive(...)"}, execution_count=1)])]
    nb.metadata["widgets"] = {WIDGET_STATE: {"state": models, "version_major": 2, "version_minor": 0}}
    return nb


def test_widget_views_become_their_saved_state():
    png = png_bytes()
    nb = explorer_notebook(png)
    static = with_static_widgets(nb)
    data = static.cells[1].outputs[0]["data"]
    assert set(data) == {"text/html"} and "widgets" not in static.metadata
    assert WIDGET_VIEW in nb.cells[1].outputs[0]["data"], "the notebook itself is left as it was"
    html = data["text/html"]
    assert "threshold" in html and ">0.020<" in html  # the slider's description and readout
    assert re.search(r"min_points</label><input[^>]*max=\"100\"[^>]*value=\"0\"><span[^>]*>0<", html), html
    assert base64.b64encode(png).decode() in html  # the Output widget's saved figure


def test_page_loads_nothing_from_a_network_and_asks_mathjax_for_stix():
    page = export_html(explorer_notebook(png_bytes()), f"mathjax/MathJax.js?config={MATHJAX_CONFIG}")
    assert page.count(f'class="{STATIC_CLASS}"') == 1
    assert '"STIX-Web"' in page and page.index("window.MathJax") < page.index('src="mathjax/MathJax.js')
    sources = re.findall(r'<script[^>]*\ssrc="([^"]*)"', page)
    assert sources == [f"mathjax/MathJax.js?config={MATHJAX_CONFIG}"], sources  # no require.js, no widget manager
    assert "unpkg.com" not in page and "cdnjs" not in page
