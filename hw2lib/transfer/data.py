"""The sign dataset's file format (Problem 4): labels, folders and the both/ ground truth.

The images are rendered by `hw2lib.datasets.stop_signs` (`hw2 data signs`; a problem package does not
import the simulator) into the original's layout under data/generated/signs/datasets:
train/<label>/*.jpg, test/<label>/*.jpg and both/*.jpg, each both/ image with a json beside it
holding the objects' pixel boxes {"boxes": {label: [xmin, ymin, xmax, ymax]}} (pixel edges).
"""

import json
from pathlib import Path

from hw2lib.paths import GENERATED_DIR

LABELS = ("neg", "pedestrian", "stop_sign")


def dataset_dir(size: str = "full") -> Path:
    """data/generated/signs/datasets (full) or data/generated/signs-<size>/datasets (the parent folder holds the
    set's manifest and views.json)."""
    return GENERATED_DIR / ("signs" if size == "full" else f"signs-{size}") / "datasets"


def read_boxes(json_path) -> dict:
    """{label: [xmin, ymin, xmax, ymax]} of a both/ scene's json."""
    return json.loads(Path(json_path).read_text())["boxes"]
