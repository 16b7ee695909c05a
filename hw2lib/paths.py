"""Where the workbook keeps its files.

`DATA_DIR` holds the small committed inputs, `GENERATED_DIR` the git-ignored cache of rendered
datasets. `SHARED_DATA` is the optional folder with the original course data (never copied into the
repository); set HW2_SHARED_DATA to point elsewhere. `REAL_LIDAR_DIR` holds real CARMEN laser logs
(read only, never copied; HW2_REAL_LIDAR).
"""

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
DATA_DIR = REPO_ROOT / "data"
GENERATED_DIR = DATA_DIR / "generated"
SCANS_DIR = DATA_DIR / "scans"
CHESSBOARDS_DIR = DATA_DIR / "chessboards"
SHARED_DATA = Path(os.environ.get("HW2_SHARED_DATA", REPO_ROOT.parent / "shared" / "data" / "aa274"))
# Real indoor lidar logs (CARMEN, Problem 2's real-scan part), beside the course data; HW2_REAL_LIDAR overrides.
REAL_LIDAR_DIR = Path(os.environ.get("HW2_REAL_LIDAR", SHARED_DATA.parent / "lidar_real_dev"))


def shared_path(*parts: str) -> Path | None:
    """Path to original course data under SHARED_DATA, or None when it is not on this machine."""
    path = SHARED_DATA.joinpath(*parts)
    return path if path.exists() else None
