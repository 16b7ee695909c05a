"""JupyterLab on a free local port and Debian's Chromium driven by Playwright, for the browser tests.

The server serves a temporary copy of notebooks/ (so nothing it saves lands in the repository) with
temporary settings, runtime and workspace folders; its kernels inherit HW2_QUICK=1 (the notebooks'
quick data sets) and this tree on PYTHONPATH. Chromium is the system `chromium` (no browser is
downloaded); without it the tests skip, except under CI, where they fail.
"""

import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from hw2lib.paths import REPO_ROOT

NOTEBOOKS = REPO_ROOT / "notebooks"
LAB_START_SECONDS = 120
RUN_ALL_TIMEOUT_S = 1800  # a hung notebook's limit, not the time budget
INTERACTIVE = {"P0_turtlebot_lab.ipynb", "P2_line_extraction.ipynb"}  # clicked and slid after their run
# User settings for the test server: every cell in the DOM (no windowing, so every output is
# rendered), no autosave, widget state saved with the notebook, no news or update pop-ups.
LAB_SETTINGS = {
    "@jupyterlab/notebook-extension/tracker.jupyterlab-settings": {"windowingMode": "none"},
    "@jupyterlab/docmanager-extension/plugin.jupyterlab-settings": {"autosave": False},
    "@jupyter-widgets/jupyterlab-manager/plugin.jupyterlab-settings": {"saveState": True},
    "@jupyterlab/apputils-extension/notification.jupyterlab-settings": {"fetchNews": "false",
                                                                        "checkForUpdates": False},
}


def chromium_executable() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def is_root() -> bool:
    return hasattr(os, "geteuid") and os.geteuid() == 0


def write_settings(settings_dir: Path) -> None:
    for name, values in LAB_SETTINGS.items():
        path = settings_dir / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(values))


def kernel_environment(home: Path) -> dict:
    """The server's (and so its kernels') environment: this tree first on the path, quick data sets,
    key figures kept out of build/, Jupyter's folders in `home`."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(REPO_ROOT), os.environ.get("PYTHONPATH")])),
           "HW2_QUICK": "1", "HW2_SUMMARY_DIR": str(home / "summary"), "MPLBACKEND": "Agg",
           "JUPYTER_RUNTIME_DIR": str(home / "runtime"), "JUPYTER_CONFIG_DIR": str(home / "config"),
           "JUPYTERLAB_SETTINGS_DIR": str(home / "settings"), "JUPYTERLAB_WORKSPACES_DIR": str(home / "workspaces"),
           "JUPYTER_PLATFORM_DIRS": "1", "PYDEVD_DISABLE_FILE_VALIDATION": "1"}
    env.pop("HW2_P3_SCALE", None)  # the notebook's own quick default (5 % of the windows)
    return env


def wait_for_server(url: str, process: subprocess.Popen, log: Path) -> None:
    deadline = time.monotonic() + LAB_START_SECONDS
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"JupyterLab exited ({process.returncode}):\n{log.read_text()[-3000:]}")
        try:
            with urllib.request.urlopen(f"{url}/api/status", timeout=2):
                return
        except OSError:
            time.sleep(0.5)
    raise RuntimeError(f"JupyterLab did not answer at {url} in {LAB_START_SECONDS} s:\n{log.read_text()[-3000:]}")


@pytest.fixture(scope="session")
def chromium_path() -> str:
    path = chromium_executable()
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing in CI (.ci/run installs Debian's chromium package)")
        pytest.skip("chromium not installed (apt-get install chromium); the browser tests need it")
    return path


@pytest.fixture(scope="session")
def browser(chromium_path):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        # Pages stay open in the background while later notebooks run: no throttling of their timers
        # and drawing, or a click test on an earlier page waits on a frozen canvas.
        args = ["--disable-background-timer-throttling", "--disable-renderer-backgrounding",
                "--disable-backgrounding-occluded-windows"] + (["--no-sandbox"] if is_root() else [])
        chromium = playwright.chromium.launch(executable_path=chromium_path, headless=True, args=args)
        yield chromium
        chromium.close()


@pytest.fixture(scope="session")
def lab(tmp_path_factory, chromium_path):
    """A running JupyterLab: {'url', 'root'} (root: the folder of notebook copies it serves)."""
    home = tmp_path_factory.mktemp("jupyter")
    root = home / "notebooks"
    shutil.copytree(NOTEBOOKS, root, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    write_settings(home / "settings")
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    command = [sys.executable, "-m", "jupyterlab", "--no-browser", f"--port={port}", "--ip=127.0.0.1",
               f"--ServerApp.root_dir={root}", "--IdentityProvider.token=", "--ServerApp.password=",
               "--ServerApp.disable_check_xsrf=True", "--LabApp.expose_app_in_browser=True",
               "--LabApp.news_url=", "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
               "--KernelManager.transport_encryption=auto"]  # as `make lab`: CurveZMQ to the kernel
    if is_root():
        command.append("--allow-root")
    log = home / "lab.log"
    with log.open("w") as out:
        process = subprocess.Popen(command, env=kernel_environment(home), cwd=root, stdout=out,
                                   stderr=subprocess.STDOUT)
    try:
        wait_for_server(url, process, log)
        yield {"url": url, "root": root, "log": log}
    finally:
        process.terminate()
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()


# JavaScript run in the JupyterLab page (window.jupyterapp: --LabApp.expose_app_in_browser).
JS_NOTEBOOK_READY = """async () => {
  const panel = window.jupyterapp.shell.currentWidget;
  await panel.context.ready;
  await panel.sessionContext.ready;
  while (!panel.sessionContext.session?.kernel) await new Promise(r => setTimeout(r, 200));
}"""
JS_RUN = """(command) => {
  window.__hw2_run = null;
  window.jupyterapp.commands.execute(command).then(
    ok => { window.__hw2_run = {ok: ok}; }, err => { window.__hw2_run = {error: String(err)}; });
}"""
JS_RUN_DONE = """() => window.__hw2_run !== null
  && window.jupyterapp.shell.currentWidget.sessionContext.session.kernel.status === 'idle'"""
JS_APPEND_CELL = """(source) => {
  const panel = window.jupyterapp.shell.currentWidget;
  const model = panel.content.model;
  model.sharedModel.insertCell(model.cells.length, {cell_type: 'code', source: source});
  panel.content.activeCellIndex = model.cells.length - 1;
}"""
JS_CELLS = """() => {
  const panel = window.jupyterapp.shell.currentWidget;
  return [...panel.content.model.cells].map(cell => ({
    type: cell.type, count: cell.type === 'code' ? cell.executionCount : null,
    outputs: cell.type === 'code' ? cell.outputs.toJSON() : []}));
}"""
JS_IMAGES = """() => [...window.jupyterapp.shell.currentWidget.node.querySelectorAll('.jp-OutputArea-output img')]
  .map(img => ({loaded: img.complete && img.naturalWidth > 0, width: img.naturalWidth,
                shown: img.getBoundingClientRect().width > 0}))"""


# The kernel's CPU time so far (itself and the processes it waited for), printed by a cell run last.
KERNEL_CPU_SECONDS = """import resource as _r
print(sum(u.ru_utime + u.ru_stime for u in map(_r.getrusage, (_r.RUSAGE_SELF, _r.RUSAGE_CHILDREN))))"""


class LabNotebook:
    """One notebook open in JupyterLab in its own browser page."""

    def __init__(self, page, name: str):
        self.page, self.name = page, name

    def run(self, command: str, timeout_s: float) -> dict:
        """Execute a JupyterLab command that runs cells; wait until it resolves and the kernel is idle."""
        self.page.evaluate(JS_RUN, command)
        self.page.wait_for_function(JS_RUN_DONE, timeout=timeout_s * 1000, polling=500)
        return self.page.evaluate("window.__hw2_run")

    def run_all(self, timeout_s: float = 600) -> dict:
        return self.run("notebook:run-all-cells", timeout_s)

    def append_and_run(self, source: str, timeout_s: float = 120) -> list[dict]:
        """Add a code cell at the end, run it, return its outputs (nbformat dicts)."""
        self.page.evaluate(JS_APPEND_CELL, source)
        self.run("notebook:run-cell", timeout_s)
        return self.cells()[-1]["outputs"]

    def cells(self) -> list[dict]:
        return self.page.evaluate(JS_CELLS)

    def images(self) -> list[dict]:
        return self.page.evaluate(JS_IMAGES)

    def save(self) -> None:
        self.page.evaluate("() => window.jupyterapp.commands.execute('docmanager:save')")
        self.page.wait_for_function("() => !window.jupyterapp.shell.currentWidget.context.model.dirty", timeout=60000)

    def close(self) -> None:
        self.page.evaluate("() => window.jupyterapp.shell.currentWidget.sessionContext.shutdown()")
        self.page.close()


def open_notebook(browser, lab: dict, name: str) -> LabNotebook:
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.set_default_timeout(120_000)
    page.goto(f"{lab['url']}/lab/tree/{name}?reset", wait_until="domcontentloaded")
    page.wait_for_function("() => window.jupyterapp?.shell?.currentWidget?.sessionContext", polling=250)
    page.evaluate(JS_NOTEBOOK_READY)
    return LabNotebook(page, name)


@pytest.fixture(scope="session")
def notebooks_run(browser, lab):
    """Each notebook run once in JupyterLab (all cells) and saved, on first request. The pages of
    INTERACTIVE notebooks (and their kernels) stay open for the tests that use them; others are closed."""
    runs = {}

    def run(name: str) -> dict:
        if name not in runs:
            notebook = open_notebook(browser, lab, name)
            start = time.perf_counter()
            try:
                result = notebook.run_all(RUN_ALL_TIMEOUT_S)
            except Exception:
                notebook.close()  # its kernel stops with it
                raise
            seconds = time.perf_counter() - start
            notebook.save()  # with its widget state (jupyterlab-manager's saveState), for the HTML page test
            runs[name] = {"notebook": notebook, "result": result, "seconds": seconds, "cells": notebook.cells(),
                          "images": notebook.images(), "path": lab["root"] / name}
            usage = notebook.append_and_run(KERNEL_CPU_SECONDS)
            runs[name]["kernel_cpu_seconds"] = float(usage[0]["text"]) if usage else None
            if name not in INTERACTIVE:
                notebook.close()
                runs[name]["notebook"] = None
        return runs[name]

    yield run
    for entry in runs.values():
        if entry["notebook"] is not None:
            entry["notebook"].close()
