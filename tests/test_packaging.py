"""The installed package: a wheel built from the committed files, installed into a fresh venv, gives an
`hw2` whose `hw2 lines` runs from any folder on the scans shipped inside the wheel and writes nothing
into site-packages.

No download: the wheel is built without build isolation (setuptools of the test's own environment),
installed with --no-deps, and the fresh venv sees the dependencies through a .pth file naming this
environment's site-packages (a `--system-site-packages` venv would see the base interpreter's, not
this venv's).
"""

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from hw2lib.paths import REPO_ROOT

SCAN_NAME = re.compile(r"rangeData_(\d+)_(\d+)_(\d+)\.csv")   # the course format: x, y, beams in the name


def _committed_copy(dest: Path) -> Path:
    """The tree's committed files (working-tree content) copied to dest: the wheel is built from what git
    ships, and the build's scratch folders stay out of the checkout."""
    names = subprocess.run(["git", "ls-files", "-z"], cwd=REPO_ROOT, capture_output=True, text=True,
                           check=True).stdout.split("\0")
    for name in filter(None, names):
        if (REPO_ROOT / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO_ROOT / name, dest / name)
    return dest


def _run(argv, **kwargs):
    result = subprocess.run(argv, capture_output=True, text=True, timeout=180, **kwargs)
    assert result.returncode == 0, f"{' '.join(map(str, argv))}: exit {result.returncode}\n{result.stderr[-3000:]}"
    return result


def _snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns) for p in folder.rglob("*")}


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv folder, its site-packages, a clean environment for running it) with the wheel installed."""
    root = tmp_path_factory.mktemp("packaging")
    source = _committed_copy(root / "source")
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--quiet",
          "--wheel-dir", str(root / "wheels"), str(source)])
    (wheel,) = (root / "wheels").glob("hw2lib-*.whl")
    venv = root / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    python = venv / "bin" / "python"
    site = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"]).stdout.strip())
    (site / "shared-dependencies.pth").write_text(sysconfig.get_path("purelib") + "\n")
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-index", "--quiet",
          str(wheel)])
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "HW2_", "VIRTUAL_ENV"))}
    env.update(HOME=str(root / "home"), XDG_CACHE_HOME=str(root / "cache"), MPLBACKEND="Agg")
    return venv, site, env


def test_the_wheel_ships_the_committed_inputs(installed):
    _, site, _ = installed
    scans = sorted(p.name for p in (site / "hw2lib/data/scans").glob("*.csv"))
    boards = sorted((site / "hw2lib/data/chessboards").glob("board_*.png"))
    assert scans == sorted(p.name for p in (REPO_ROOT / "hw2lib/data/scans").glob("*.csv")) and len(scans) == 3
    assert len(boards) == 20 and (site / "hw2lib/data/chessboards/ground_truth.json").is_file()


def test_hw2_lines_runs_from_any_folder_on_the_shipped_scans(installed, tmp_path):
    venv, site, env = installed
    before = _snapshot(site)
    where = _run([str(venv / "bin/python"), "-c", "import hw2lib, hw2lib.paths as p; print(hw2lib.__file__);"
                  "print(p.IN_CHECKOUT, p.DATA_DIR)"], cwd=tmp_path, env=env).stdout.split()
    assert Path(where[0]).is_relative_to(site), f"hw2lib imported from {where[0]}, not the installed copy"
    assert where[1:] == ["False", str(Path(env["XDG_CACHE_HOME"]) / "hw2lib")]

    text = _run([str(venv / "bin/hw2"), "lines"], cwd=tmp_path, env=env).stdout
    report = json.loads(_run([str(venv / "bin/hw2"), "lines", "--json"], cwd=tmp_path, env=env).stdout)

    files = [Path(s["file"]) for s in report["scans"]]
    assert [f.parent for f in files] == [site / "hw2lib/data/scans"] * 3
    assert {f.name for f in files} == {p.name for p in (REPO_ROOT / "hw2lib/data/scans").glob("*.csv")}
    for scan, path in zip(report["scans"], files, strict=True):
        beams = int(SCAN_NAME.fullmatch(path.name).group(3))
        assert scan["n_points"] == beams and scan["n_lines"] > 0, scan
        assert f"{path}: {beams} points" in text
    assert _snapshot(site) == before, "hw2 lines wrote into site-packages"
    assert not list(tmp_path.iterdir()), "hw2 lines wrote into the folder it ran from"
