"""plots.py: Figure 4 draws the fitted lines and reports how far the corners are off them."""

import numpy as np

from hw2lib import calibration as cal
from hw2lib.calibration import corners as cn
from hw2lib.calibration import undistort as und
from hw2lib.paths import CHESSBOARDS_DIR

N_COLS, N_ROWS = 7, 9


def test_figure_4_draws_fitted_lines_that_straighten(truth, calibration):
    """The outer corner rows bow in the original (true corners: no noise) and lie on straight lines
    after undistortion with A and k; Figure 4 draws the fitted lines and reports the distances."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hw2lib.calibration import plots as cp

    A, k = truth["K"], truth["dist_k"]
    corners = truth["views"][3]["corners_px"]

    def bend(c):
        return max(np.abs(und.line_fit(line)[2]).max() for line in cp.outer_corner_lines(c, N_COLS, N_ROWS))

    assert bend(corners) > 0.3 and bend(und.undistort_points(corners, A, k)) < 1e-6
    c, d, off = und.line_fit(np.array([[0.0, 1.0], [1.0, 2.0], [2.0, 3.0]]))
    np.testing.assert_allclose(np.abs(d), np.sqrt([0.5, 0.5])) and np.testing.assert_allclose(off, 0, atol=1e-12)
    image = cn.read_grey(CHESSBOARDS_DIR / truth["views"][3]["file"])
    fig = cp.plot_undistortion_triples(cal.undistortImages([image], A, k), corners=[corners], A=A, dist_k=k)
    axes = fig.axes
    assert len(axes) == 3 and all(len(ax.lines) == 8 for ax in axes)  # 4 fitted lines + 4 corner rows each
    bends = [float(ax.get_title().split("max ")[1].split(" px")[0]) for ax in axes]
    assert bends[0] == bends[1] > 0.3 and bends[2] < 0.01
    plt.close(fig)
