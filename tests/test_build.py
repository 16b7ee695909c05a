"""`python -m hw2lib.build` (what `make run` calls) and key-figure recording."""

import json

import nbformat

from hw2lib import build
from hw2lib.report import key_figures


def _notebook(path, source):
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(source)]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, path)


def test_build_executes_writes_html_and_collects_figures(tmp_path, capsys):
    src = tmp_path / "nbs"
    src.mkdir()
    _notebook(src / "P9_demo.ipynb", "from hw2lib.report import key_figures\nkey_figures('P9', {'answer': 42})")
    _notebook(src / "P8_broken.ipynb", "raise ValueError('wrong answer')")
    out = tmp_path / "build"
    status = build.main(["--out", str(out), "--notebooks", str(src)])
    assert status == 1  # one notebook failed, and the run says so
    summary = json.loads((out / "summary.json").read_text())
    assert summary["figures"] == {"P9": {"answer": 42}}
    runs = {r["notebook"]: r for r in summary["notebooks"]}
    assert runs["P9_demo.ipynb"]["ok"] and not runs["P8_broken.ipynb"]["ok"]
    assert "ValueError" in runs["P8_broken.ipynb"]["error"]
    html = (out / "P9_demo.html").read_text()
    assert html.count("<html") == 1
    # equations without a network: the page loads the MathJax copied beside it, no CDN
    assert 'src="mathjax/MathJax.js?config=' in html and "libs/mathjax" not in html
    assert (out / "mathjax" / "MathJax.js").is_file() and (out / "mathjax" / "jax" / "output" / "HTML-CSS").is_dir()
    executed = nbformat.read(out / "P9_demo.ipynb", as_version=4)
    assert executed.cells[0].outputs, "executed notebook keeps its outputs"
    printed = capsys.readouterr().out
    assert "answer" in printed and "FAILED" in printed


def test_key_figures_without_a_build_only_displays(tmp_path, monkeypatch):
    monkeypatch.delenv("HW2_SUMMARY_DIR", raising=False)
    table = key_figures("P7", {"rms": 0.5})
    assert "rms" in repr(table) and "<table>" in table._repr_html_()
    monkeypatch.setenv("HW2_SUMMARY_DIR", str(tmp_path))
    key_figures("P7", {"rms": 0.5})
    assert json.loads((tmp_path / "P7.json").read_text()) == {"rms": 0.5}


def test_notebook_environment_runs_p3_full_size_without_progress_bars_and_keeps_set_values():
    assert build.notebook_environment({}) == {"HW2_P3_SCALE": "1", "TQDM_DISABLE": "1"}
    assert build.notebook_environment({"HW2_P3_SCALE": "0.05"}) == {"TQDM_DISABLE": "1"}
    assert build.notebook_environment({"HW2_QUICK": "1"}) == {"TQDM_DISABLE": "1"}
    assert build.notebook_environment({"HW2_QUICK": "0"})["HW2_P3_SCALE"] == "1"


def test_build_sets_the_notebook_environment_before_running(tmp_path, monkeypatch):
    import os

    for name in ("HW2_P3_SCALE", "TQDM_DISABLE", "HW2_QUICK", "HW2_SUMMARY_DIR"):
        monkeypatch.delenv(name, raising=False)  # and restored after the test
    (tmp_path / "empty").mkdir()
    assert build.main(["--out", str(tmp_path / "build"), "--notebooks", str(tmp_path / "empty")]) == 2
    assert os.environ["HW2_P3_SCALE"] == "1" and os.environ["TQDM_DISABLE"] == "1"


def test_strip_progress_bars_removes_tqdm_widgets_only():
    bar = nbformat.v4.new_output("display_data", data={
        "text/plain": "HOG (original):   0%|          | 0/375 [00:00<?, ?batch/s]",
        "application/vnd.jupyter.widget-view+json": {"model_id": "x", "version_major": 2, "version_minor": 0}})
    explorer = nbformat.v4.new_output("display_data", data={
        "text/plain": "interactive(children=(Dropdown(description='split'),))",
        "application/vnd.jupyter.widget-view+json": {"model_id": "y", "version_major": 2, "version_minor": 0}})
    text = nbformat.v4.new_output("stream", name="stdout", text="a | b | 1/2 [not a widget]\n")
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("x", outputs=[bar, explorer, text]), nbformat.v4.new_markdown_cell("m")]
    assert build.strip_progress_bars(nb) == 1
    assert nb.cells[0].outputs == [explorer, text]
