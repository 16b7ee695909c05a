"""Where the workbook keeps its files, in a checkout and in an installed copy alike.

`PACKAGE_DATA` (hw2lib/data/) holds the small committed inputs the commands read by default: the
three course scans (`SCANS_DIR`) and the synthetic chessboards (`CHESSBOARDS_DIR`). They ship in
the wheel as package data, so an installed `hw2 lines` finds them from any folder.

`DATA_DIR` is the writable folder: `$HW2_DATA` when set, else the checkout's data/ when hw2lib runs
from a checkout (a folder with pyproject.toml beside hw2lib/, as `make` uses it), else the user's
cache folder (`$XDG_CACHE_HOME/hw2lib`, by default ~/.cache/hw2lib). Rendered datasets, caches and
checkpoints go under `GENERATED_DIR` inside it; nothing is ever written into site-packages.
:func:`regenerated_dir` says where `hw2 data` rewrites a committed input.

`SHARED_DATA` is the optional folder with the original course data (never copied into the
repository); set HW2_SHARED_DATA to point elsewhere. `REAL_LIDAR_DIR` holds real CARMEN laser logs
(read only, never copied; HW2_REAL_LIDAR).
"""

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
REPO_ROOT = PACKAGE_DIR.parent   # the checkout (in an installed copy: the site-packages folder)
IN_CHECKOUT = (REPO_ROOT / "pyproject.toml").is_file()

PACKAGE_DATA = PACKAGE_DIR / "data"
SCANS_DIR = PACKAGE_DATA / "scans"
CHESSBOARDS_DIR = PACKAGE_DATA / "chessboards"


def user_cache_dir(environ=os.environ) -> Path:
    """The per-user cache folder of an installed copy: $XDG_CACHE_HOME/hw2lib, else ~/.cache/hw2lib."""
    cache = environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache) / "hw2lib"


def data_dir(environ=os.environ, in_checkout: bool = IN_CHECKOUT) -> Path:
    """The writable data folder: $HW2_DATA, else the checkout's data/, else the user cache folder."""
    if environ.get("HW2_DATA"):
        return Path(environ["HW2_DATA"])
    return REPO_ROOT / "data" if in_checkout else user_cache_dir(environ)


DATA_DIR = data_dir()
GENERATED_DIR = DATA_DIR / "generated"
SHARED_DATA = Path(os.environ.get("HW2_SHARED_DATA", REPO_ROOT.parent / "shared" / "data" / "aa274"))
# Real indoor lidar logs (CARMEN, Problem 2's real-scan part), beside the course data; HW2_REAL_LIDAR overrides.
REAL_LIDAR_DIR = Path(os.environ.get("HW2_REAL_LIDAR", SHARED_DATA.parent / "lidar_real_dev"))


def regenerated_dir(name: str, in_checkout: bool = IN_CHECKOUT) -> Path:
    """Where `hw2 data NAME` writes a committed input (scans, chessboards) by default: its committed
    folder in a checkout, DATA_DIR/NAME in an installed copy (the shipped one stays as built)."""
    return PACKAGE_DATA / name if in_checkout else DATA_DIR / name


def shared_path(*parts: str) -> Path | None:
    """Path to original course data under SHARED_DATA, or None when it is not on this machine."""
    path = SHARED_DATA.joinpath(*parts)
    return path if path.exists() else None
