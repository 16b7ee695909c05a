"""The executed notebooks' HTML pages (what `make run` writes) opened offline in Chromium.

The pages are exported by hw2lib.html_export from the notebooks the JupyterLab tests ran and saved
(with their widget state): P1, whose equations include the two that MathJax's missing TeX fonts broke,
and P2, with its line-extraction explorer.
"""

import nbformat
import pytest

from hw2lib.html_export import STATIC_CLASS, bundle_mathjax, export_html

PAGES = ["P1_camera_calibration.ipynb", "P2_line_extraction.ipynb"]
MATHJAX_DONE = """() => window.MathJax && MathJax.Hub && MathJax.Hub.queue
    && MathJax.Hub.queue.pending === 0 && MathJax.Hub.queue.running === 0
    && document.querySelectorAll('script[type^="math/tex"]').length > 0"""
MATH_REPORT = """() => ({
    expressions: document.querySelectorAll('script[type^="math/tex"]').length,
    typeset: document.querySelectorAll('span.MathJax').length,
    errors: document.querySelectorAll('.MathJax_Error, merror').length,
    error_text: document.body.innerText.includes('Math Processing Error'),
    font: MathJax.OutputJax['HTML-CSS'].fontInUse})"""
WIDGET_REPORT = f"""() => [...document.querySelectorAll('.{STATIC_CLASS}')].map(w => ({{
    readouts: [...w.querySelectorAll('.hw2-value')].map(r => r.textContent),
    images: [...w.querySelectorAll('img')].map(img => img.complete && img.naturalWidth > 0),
    shown: w.getBoundingClientRect().height > 0}}))"""


@pytest.fixture(scope="module")
def pages(notebooks_run, tmp_path_factory):
    """The HTML page of each of PAGES, exported from its JupyterLab run, beside a MathJax copy."""
    out = tmp_path_factory.mktemp("pages")
    mathjax_url = bundle_mathjax(out)
    paths = {}
    for name in PAGES:
        nb = nbformat.read(notebooks_run(name)["path"], as_version=4)
        paths[name] = out / name.replace(".ipynb", ".html")
        paths[name].write_text(export_html(nb, mathjax_url))
    return paths


def open_offline(browser, path):
    """Open the page with every request off this machine blocked; returns (page, failed, external)."""
    page = browser.new_page(viewport={"width": 1200, "height": 900})
    failed, external = [], []
    page.on("requestfailed", lambda request: failed.append(request.url))
    page.route("**/*", lambda route: (external.append(route.request.url), route.abort())
               if not route.request.url.startswith(("file:", "data:", "about:")) else route.continue_())
    page.goto(path.as_uri(), wait_until="domcontentloaded", timeout=120_000)
    return page, failed, external


@pytest.mark.parametrize("name", PAGES)
def test_html_page_typesets_every_equation_offline(browser, pages, name):
    page, failed, external = open_offline(browser, pages[name])
    page.wait_for_function(MATHJAX_DONE, timeout=120_000, polling=500)
    math = page.evaluate(MATH_REPORT)
    page.close()
    assert not math["errors"] and not math["error_text"], math
    assert math["typeset"] == math["expressions"] > 10, math  # every $...$ became typeset math
    assert math["font"] == "STIX-Web", math  # the fonts the bundled MathJax ships
    assert not [url for url in failed if not url.startswith("about:")], failed  # every font file it asked for exists
    assert not external, external


def test_html_page_shows_the_explorer_widget_offline(browser, pages):
    page, failed, external = open_offline(browser, pages["P2_line_extraction.ipynb"])
    page.wait_for_load_state("load", timeout=120_000)
    widgets = page.evaluate(WIDGET_REPORT)
    live_views = page.locator('script[type="application/vnd.jupyter.widget-view+json"]').count()
    page.close()
    explorers = [w for w in widgets if len(w["readouts"]) == 5]  # threshold, min points, min length, p2p, lambda
    assert len(explorers) == 1, widgets
    assert explorers[0]["readouts"][:2] == ["0.020", "4"], explorers[0]  # the sliders' saved values
    assert explorers[0]["images"] == [True] and explorers[0]["shown"], explorers[0]  # the saved plot
    assert live_views == 0 and not external, (live_views, external)  # nothing waits for a CDN
