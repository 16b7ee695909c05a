"""Problem 1, camera calibration (Zhang 2000). The student file is `zhang.py` (the original's
cam_calibrator.py); the package exports the handout's names and the pipeline:

    from hw2lib import calibration as cal
    H = cal.estimateHomography(u, v, X, Y)

Modules: zhang (the handout's functions), refine (Sec. 3.3-3.4: k, maximum likelihood), pipeline
(`calibrate`, the OpenCV reference), undistort (resampling, ROS YAML), boards (synthetic chessboards),
corners (detection and ordering), plots (Figures 1-4; the only module that imports matplotlib).
"""

from hw2lib.calibration.pipeline import Calibration, calibrate, calibrate_opencv, check_views
from hw2lib.calibration.refine import refine_calibration, reprojection_errors, rms
from hw2lib.calibration.zhang import (
    HANDOUT_DIST_K,
    CalibrationError,
    estimateHomography,
    genCornerCoordinates,
    getCameraIntrinsics,
    getExtrinsics,
    transformWorld2NormImageDist,
    transformWorld2NormImageUndist,
    transformWorld2PixImageDist,
    transformWorld2PixImageUndist,
    undistortImages,
    writeCalibrationYaml,
)

__all__ = ["HANDOUT_DIST_K", "Calibration", "CalibrationError", "calibrate", "calibrate_opencv", "check_views",
           "estimateHomography", "genCornerCoordinates", "getCameraIntrinsics", "getExtrinsics",
           "refine_calibration", "reprojection_errors", "rms", "transformWorld2NormImageDist",
           "transformWorld2NormImageUndist", "transformWorld2PixImageDist", "transformWorld2PixImageUndist",
           "undistortImages", "writeCalibrationYaml"]
