import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

from hw2lib.paths import CHESSBOARDS_DIR, SHARED_DATA, shared_path  # noqa: E402


@pytest.fixture
def shared_data():
    """Return a function giving a path under the original course data, skipping when it is absent."""

    def get(*parts):
        path = shared_path(*parts)
        if path is None:
            pytest.skip(f"original course data not found at {SHARED_DATA.joinpath(*parts)} "
                        "(set HW2_SHARED_DATA to the folder holding astra_23/ and range_scans/)")
        return path

    return get


@pytest.fixture(scope="session")
def truth():
    """Ground truth of the committed synthetic chessboards."""
    from hw2lib.calibration import boards

    return boards.load_ground_truth(CHESSBOARDS_DIR)


@pytest.fixture(scope="session")
def detections():
    """Corners detected in the committed synthetic chessboards (shared by the P1 tests)."""
    from hw2lib.calibration import corners

    return corners.detect_folder(CHESSBOARDS_DIR)
