"""Execute every notebook headless into build/: executed .ipynb, an HTML page each, summary.json.

    python -m hw2lib.build [--out build] [--only P2]

Each notebook records its key figures with `hw2lib.report.key_figures`; they are collected into
build/summary.json and printed as one table. The notebooks run with NOTEBOOK_ENV in their environment
(values already set are kept): Problem 3 at full size unless HW2_QUICK is set; progress bars are
removed from the saved outputs. The HTML pages (hw2lib.html_export) work without a network: MathJax
is copied into build/mathjax/ and widgets are drawn from their saved state.
"""

import argparse
import json
import os
import re
import sys
import time
from pathlib import Path

from hw2lib import safe_io
from hw2lib.html_export import WIDGET_VIEW, bundle_mathjax, export_html
from hw2lib.paths import REPO_ROOT

NOTEBOOK_DIR = REPO_ROOT / "notebooks"


# The executed notebooks' environment: HW2_P3_SCALE=1 runs Problem 3 on the full rendered set (6000
# training windows); TQDM_DISABLE=1 turns off the terminal progress bars (tqdm's notebook bars ignore it:
# `strip_progress_bars` removes those from the executed notebooks).
NOTEBOOK_ENV = {"HW2_P3_SCALE": "1", "TQDM_DISABLE": "1"}


def notebook_environment(environ) -> dict:
    """The variables of NOTEBOOK_ENV to add to `environ`: those it does not set; no full-size P3 under HW2_QUICK."""
    quick = environ.get("HW2_QUICK", "") not in ("", "0")
    return {k: v for k, v in NOTEBOOK_ENV.items() if k not in environ and not (quick and k == "HW2_P3_SCALE")}


# The text of a tqdm progress bar ("desc:  40%|####      | 4/10 [00:01<00:02, 3.1it/s]").
PROGRESS_BAR = re.compile(r"\|[^|]*\| *[\d.]+[kMG]?(/[\d.?]+[kMG]?)? \[")


def is_progress_bar(output) -> bool:
    """Whether a cell output is a progress-bar widget (tqdm in a notebook): its state is stale once saved."""
    data = output.get("data", {})
    return WIDGET_VIEW in data and bool(PROGRESS_BAR.search(str(data.get("text/plain", ""))))


def strip_progress_bars(nb) -> int:
    """Remove the progress-bar widgets from every cell's outputs; returns how many were removed."""
    removed = 0
    for cell in nb.cells:
        if cell.get("cell_type") == "code":
            kept = [o for o in cell.get("outputs", []) if not is_progress_bar(o)]
            removed += len(cell["outputs"]) - len(kept)
            cell["outputs"] = kept
    return removed


def execute_notebook(path: Path, out_dir: Path, timeout: int = 1800, mathjax_url: str | None = None) -> dict:
    import nbformat
    import zmq
    from nbclient import NotebookClient
    from traitlets.config import Config

    nb = nbformat.read(path, as_version=4)
    config = Config()
    if zmq.has("curve"):  # CurveZMQ to the kernel, which otherwise warns of plain TCP at every start
        config.KernelManager.transport_encryption = "auto"
    client = NotebookClient(nb, timeout=timeout, kernel_name="python3", config=config,
                            resources={"metadata": {"path": str(path.parent)}})
    start = time.perf_counter()
    error = None
    try:
        client.execute()
    except Exception as err:  # the executed notebook, with its traceback, is still written
        if hasattr(err, "ename"):  # nbclient's CellExecutionError: name the error the cell raised
            error = f"{err.ename}: {err.evalue}"
        else:
            error = f"{type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}"
    seconds = time.perf_counter() - start
    strip_progress_bars(nb)
    safe_io.write_text(out_dir / path.name, nbformat.writes(nb).rstrip("\n") + "\n")  # as nbformat.write
    html = export_html(nb, mathjax_url or bundle_mathjax(out_dir))
    safe_io.write_text(out_dir / path.with_suffix(".html").name, html)
    return {"notebook": path.name, "seconds": round(seconds, 1), "ok": error is None, "error": error}


def summary_table(runs: list[dict], figures: dict) -> str:
    width = max([len(k) for f in figures.values() for k in f] + [28])
    lines = [f"{'notebook / key figure':<{width + 4}} {'value':>10}", "-" * (width + 16)]
    for run in runs:
        status = "ok" if run["ok"] else f"FAILED ({run['error']})"
        lines.append(f"{run['notebook']:<{width + 4}} {run['seconds']:>8.1f} s  {status}")
        problem = run["notebook"].split("_")[0]
        for key, value in figures.get(problem, {}).items():
            shown = f"{value:.4g}" if isinstance(value, float) else str(value)
            lines.append(f"    {key:<{width}} {shown:>10}")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=REPO_ROOT / "build")
    parser.add_argument("--only", nargs="*", help="problem prefixes to run, e.g. P1 P2")
    parser.add_argument("--notebooks", type=Path, default=NOTEBOOK_DIR, help="folder of P*.ipynb notebooks")
    args = parser.parse_args(argv)

    out_dir = args.out.resolve()
    summary_dir = out_dir / "summary"
    summary_dir.mkdir(parents=True, exist_ok=True)
    os.environ["HW2_SUMMARY_DIR"] = str(summary_dir)
    os.environ.update(notebook_environment(os.environ))

    notebooks = sorted(args.notebooks.glob("P*.ipynb"))
    if not notebooks:
        print(f"no notebooks P*.ipynb in {args.notebooks}", file=sys.stderr)
        return 2
    if args.only:
        notebooks = [nb for nb in notebooks if nb.name.split("_")[0] in args.only]
    runs = []
    mathjax_url = bundle_mathjax(out_dir)
    for nb in notebooks:
        print(f"running {nb.name} ...", flush=True)
        runs.append(execute_notebook(nb, out_dir, mathjax_url=mathjax_url))

    figures = {p.stem: json.loads(p.read_text()) for p in sorted(summary_dir.glob("*.json"))}
    safe_io.write_text(out_dir / "summary.json", json.dumps({"notebooks": runs, "figures": figures}, indent=2))
    print()
    print(summary_table(runs, figures))
    print(f"\nexecuted notebooks and HTML pages in {out_dir}; figures in {out_dir / 'summary.json'}")
    return 0 if all(run["ok"] for run in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
