"""Problem 3: pedestrian detection with HOG features and a soft-margin linear SVM.

    from hw2lib import pedestrians as ped
    cells, descriptor = ped.hog(windows)          # the original's tf_histogram_of_oriented_gradients
    trained = ped.train(x, y, ped.SVMParams())    # the original's svm_estimator.py

Student files: hog.py (the cell histograms) and svm.py (the SVM's score, loss and labels, the custom
toy features, get_hog_data). data.py: the rendered dataset and its loaders (npz, INRIA-style folders).
"""

from hw2lib.lazy import make_lazy

_LAZY = {  # name -> module: imported on first use, so the package's constants come without torch
    "cell_histograms": "hw2lib.pedestrians.hog", "descriptor_size": "hw2lib.pedestrians.hog",
    "hog": "hw2lib.pedestrians.hog", "hog_descriptor": "hw2lib.pedestrians.hog",
    "normalize_blocks": "hw2lib.pedestrians.hog", "DEFAULTS": "hw2lib.pedestrians.svm",
    "FEATURES": "hw2lib.pedestrians.svm", "LinearSVM": "hw2lib.pedestrians.svm",
    "Objective": "hw2lib.pedestrians.svm", "SVMParams": "hw2lib.pedestrians.svm",
    "TrainedSVM": "hw2lib.pedestrians.svm", "balanced_accuracy": "hw2lib.pedestrians.svm",
    "custom_features": "hw2lib.pedestrians.svm", "get_hog_data": "hw2lib.pedestrians.svm",
    "identity_features": "hw2lib.pedestrians.svm", "load": "hw2lib.pedestrians.svm",
    "predict_labels": "hw2lib.pedestrians.svm", "svm_loss": "hw2lib.pedestrians.svm",
    "toy_data": "hw2lib.pedestrians.svm", "train": "hw2lib.pedestrians.svm"
}

__getattr__ = make_lazy(__name__, _LAZY)


__all__ = ["DEFAULTS", "FEATURES", "LinearSVM", "Objective", "SVMParams", "TrainedSVM", "balanced_accuracy",
           "cell_histograms", "custom_features", "descriptor_size", "get_hog_data", "hog", "hog_descriptor",
           "identity_features", "load", "normalize_blocks", "predict_labels", "svm_loss", "toy_data", "train"]
