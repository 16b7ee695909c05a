"""HTML pages of executed notebooks that work offline: equations and widgets with no network.

`export_html(nb, mathjax_url)` is nbconvert's "lab" page with three changes:

- MathJax (2.7, copied beside the pages by `bundle_mathjax` from the pinned `jupyter-server-mathjax`
  package) is told to use the STIX-Web fonts that package ships. Its default TeX fonts are not in the
  package; asking for them leaves accents detached, brackets unstretched and "[Math Processing Error]".
- Widgets (sliders, buttons, explorers, progress bars) are drawn from the widget state the executed
  notebook saved, as static HTML: a slider shows its description and value, an Output widget its
  saved outputs (the explorer's figure). nbconvert's own page loads a widget manager from a CDN and
  shows nothing offline.
- No script from a CDN: no require.js (nothing needs it once the widgets are static) and no mermaid
  loader (the notebooks draw no mermaid diagrams; one would show as its text).
"""

import base64
import copy
import html
import shutil
from pathlib import Path

MATHJAX_CONFIG = "TeX-AMS-MML_HTMLorMML-full,Safe"

# Read by MathJax 2 when it starts (a `window.MathJax` object set before MathJax.js loads).
MATHJAX_FONTS = """<script>
window.MathJax = {
  "HTML-CSS": {availableFonts: ["STIX-Web"], preferredFont: "STIX-Web", webFont: "STIX-Web", imageFont: null},
  SVG: {font: "STIX-Web"}
};
</script>"""

PAGE_TEMPLATE = """{%- extends 'lab/index.html.j2' -%}
{%- block html_head_js_requirejs -%}{%- endblock html_head_js_requirejs -%}
{%- block html_head_js_mathjax -%}
""" + MATHJAX_FONTS + """
{{ super() }}
{%- endblock html_head_js_mathjax -%}
{%- block html_head_js_mermaidjs -%}{%- endblock html_head_js_mermaidjs -%}
{% block jupyter_widgets %}{% endblock jupyter_widgets %}
"""

WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
MODEL_PREFIX = "IPY_MODEL_"
STATIC_CLASS = "hw2-static-widget"
WIDGET_CSS = f"""<style>
.{STATIC_CLASS} {{ border-left: 3px solid #bbb; padding: 2px 0 2px 8px; margin: 4px 0; }}
.{STATIC_CLASS} .hw2-row {{ display: flex; flex-wrap: wrap; gap: 6px; align-items: center; }}
.{STATIC_CLASS} .hw2-col {{ display: flex; flex-direction: column; gap: 4px; }}
.{STATIC_CLASS} .hw2-caption {{ color: #777; font-size: 85%; }}
.{STATIC_CLASS} label {{ min-width: 9em; display: inline-block; }}
</style>"""


def bundle_mathjax(out_dir: Path) -> str:
    """Copy MathJax (2.7, from the jupyter-server-mathjax package) into out_dir/mathjax once; returns
    the URL the HTML pages load it from, relative to out_dir."""
    import jupyter_server_mathjax

    source = Path(jupyter_server_mathjax.__file__).parent / "static"
    target = out_dir / "mathjax"
    if not (target / "MathJax.js").exists():
        shutil.copytree(source, target, dirs_exist_ok=True)
    return f"mathjax/MathJax.js?config={MATHJAX_CONFIG}"


def _models(state: dict) -> dict:
    return state.get("state", {}) if state else {}


def _ref(value) -> str | None:
    return value[len(MODEL_PREFIX):] if isinstance(value, str) and value.startswith(MODEL_PREFIX) else None


def _labelled(state: dict, control: str) -> str:
    description = html.escape(str(state.get("description", "")))
    label = f"<label>{description}</label>" if description else ""
    return f'<span class="hw2-row">{label}{control}</span>'


def output_html(output: dict) -> str:
    """One saved notebook output (as stored in an Output widget) as HTML."""
    kind = output.get("output_type")
    if kind == "stream":
        return f"<pre>{html.escape(output.get('text', ''))}</pre>"
    if kind == "error":
        return f"<pre>{html.escape(output.get('ename', ''))}: {html.escape(output.get('evalue', ''))}</pre>"
    data = output.get("data", {})
    for mime in ("image/png", "image/jpeg"):
        if mime in data:
            payload = data[mime] if isinstance(data[mime], str) else base64.b64encode(data[mime]).decode()
            return f'<img src="data:{mime};base64,{payload.strip()}">'
    if "image/svg+xml" in data:
        return data["image/svg+xml"]
    if "text/html" in data:
        return data["text/html"]
    if "text/plain" in data:
        return f"<pre>{html.escape(data['text/plain'])}</pre>"
    return ""


def readout(value, spec: str) -> str:
    """`value` as the widget's readout shows it (its `readout_format`, a format spec such as '.3f')."""
    try:
        return format(value, spec)
    except (TypeError, ValueError):
        return str(value)


def _slider(state: dict) -> str:
    value = state.get("value")
    low = value[0] if isinstance(value, list) else value
    spec = state.get("readout_format", ".2f")
    shown = "–".join(readout(v, spec) for v in value) if isinstance(value, list) else readout(value, spec)
    control = (f'<input type="range" disabled min="{state.get("min", 0)}" max="{state.get("max", 100)}" '
               f'step="{state.get("step", 1)}" value="{low}"><span class="hw2-value">{html.escape(shown)}</span>')
    return _labelled(state, control)


def _choice(state: dict) -> str:
    labels = state.get("_options_labels", [])
    index = state.get("index")
    chosen = labels[index] if isinstance(index, int) and 0 <= index < len(labels) else ""
    options = "".join(f"<option{' selected' if label == chosen else ''}>{html.escape(label)}</option>"
                      for label in labels)
    return _labelled(state, f"<select disabled>{options}</select>")


def _text(state: dict) -> str:
    value, placeholder = html.escape(str(state.get("value", ""))), html.escape(str(state.get("placeholder", "")))
    return _labelled(state, f'<input type="text" disabled value="{value}" placeholder="{placeholder}">')


def _progress(state: dict) -> str:
    return _labelled(state, f'<progress value="{state.get("value", 0)}" max="{state.get("max", 100)}"></progress>')


LEAF_RENDERERS = {
    "IntSliderModel": _slider, "FloatSliderModel": _slider, "FloatLogSliderModel": _slider,
    "IntRangeSliderModel": _slider, "FloatRangeSliderModel": _slider,
    "DropdownModel": _choice, "SelectModel": _choice, "RadioButtonsModel": _choice, "ToggleButtonsModel": _choice,
    "TextModel": _text, "TextareaModel": _text, "IntTextModel": _text, "FloatTextModel": _text,
    "BoundedIntTextModel": _text, "BoundedFloatTextModel": _text,
    "FloatProgressModel": _progress, "IntProgressModel": _progress,
    "ButtonModel": lambda s: f"<button disabled>{html.escape(str(s.get('description', '')))}</button>",
    "CheckboxModel": lambda s: _labelled(s, f'<input type="checkbox" disabled{" checked" if s.get("value") else ""}>'),
    "LabelModel": lambda s: f"<span>{html.escape(str(s.get('value', '')))}</span>",
    "HTMLModel": lambda s: f"<span>{s.get('value', '')}</span>",
    "HTMLMathModel": lambda s: f"<span>{s.get('value', '')}</span>",
}
# ipywidgets' defaults: a saved state (JupyterLab's) leaves out attributes at their default value.
INT_SLIDER = {"value": 0, "min": 0, "max": 100, "step": 1, "readout_format": "d"}
FLOAT_SLIDER = {"value": 0.0, "min": 0.0, "max": 100.0, "step": 0.1, "readout_format": ".2f"}
DEFAULTS = {
    "IntSliderModel": INT_SLIDER, "IntRangeSliderModel": {**INT_SLIDER, "value": [0, 1]},
    "FloatSliderModel": FLOAT_SLIDER, "FloatRangeSliderModel": {**FLOAT_SLIDER, "value": [0.0, 1.0]},
    "FloatLogSliderModel": {**FLOAT_SLIDER, "value": 1.0, "readout_format": ".3g"},
    "FloatProgressModel": {"value": 0.0, "max": 100.0}, "IntProgressModel": {"value": 0, "max": 100},
}
ROW_BOXES = {"HBoxModel", "GridBoxModel", "BoxModel"}
COLUMN_BOXES = {"VBoxModel", "AccordionModel", "TabModel", "StackModel"}


def widget_html(model_id: str, models: dict, seen: frozenset = frozenset()) -> str:
    """The widget `model_id` and its children as static HTML, from the saved widget state `models`."""
    model = models.get(model_id)
    if model is None or model_id in seen:
        return '<span class="hw2-caption">(widget not saved)</span>'
    name = model.get("model_name", "")
    state = {**DEFAULTS.get(name, {}), **model.get("state", {})}
    seen = seen | {model_id}
    if name in ROW_BOXES or name in COLUMN_BOXES:
        children = "".join(widget_html(child, models, seen)
                           for child in map(_ref, state.get("children", [])) if child)
        return f'<div class="{"hw2-row" if name in ROW_BOXES else "hw2-col"}">{children}</div>'
    if name == "OutputModel":
        return "<div>" + "".join(output_html(out) for out in state.get("outputs", [])) + "</div>"
    if name in LEAF_RENDERERS:
        return LEAF_RENDERERS[name](state)
    return f'<span class="hw2-caption">({html.escape(name or "widget")}: interactive only in JupyterLab)</span>'


def static_widget_html(model_id: str, models: dict) -> str:
    """A widget view's saved state, framed and captioned as a still."""
    return (f'<div class="{STATIC_CLASS}" data-model-id="{html.escape(model_id)}">{widget_html(model_id, models)}'
            '<div class="hw2-caption">saved widget state (live when the notebook runs in JupyterLab)</div>'
            "</div>")


def with_static_widgets(nb):
    """A copy of `nb` whose widget views are HTML outputs drawn from its saved widget state, and which
    carries no widget state of its own (so the page loads no widget manager)."""
    nb = copy.deepcopy(nb)
    models = _models(nb.metadata.pop("widgets", {}).get(WIDGET_STATE, {}))
    for cell in nb.cells:
        for output in cell.get("outputs", []):
            view = output.get("data", {}).pop(WIDGET_VIEW, None)
            if view is not None:
                output["data"]["text/html"] = static_widget_html(view.get("model_id", ""), models)
                output["data"].pop("text/plain", None)
    return nb


def export_html(nb, mathjax_url: str) -> str:
    """The HTML page of the executed notebook `nb`, loading MathJax from `mathjax_url`."""
    from jinja2 import DictLoader
    from nbconvert import HTMLExporter

    exporter = HTMLExporter(embed_images=True, extra_loaders=[DictLoader({"hw2_page.html.j2": PAGE_TEMPLATE})],
                            template_file="hw2_page.html.j2")
    exporter.mathjax_url = mathjax_url
    page, _ = exporter.from_notebook_node(with_static_widgets(nb))
    return page.replace("</head>", WIDGET_CSS + "\n</head>", 1)
