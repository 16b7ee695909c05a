"""Problem 3: pedestrian detection with HOG features and a soft-margin linear SVM.

    from hw2lib import pedestrians as ped
    cells, descriptor = ped.hog(windows)          # the original's tf_histogram_of_oriented_gradients
    trained = ped.train(x, y, ped.SVMParams())    # the original's svm_estimator.py

Student files: hog.py (the cell histograms) and svm.py (the SVM's score, loss and labels, the custom
toy features, get_hog_data). data.py: the rendered dataset and its loaders (npz, INRIA-style folders).
"""

from hw2lib.pedestrians.hog import cell_histograms, descriptor_size, hog, hog_descriptor, normalize_blocks
from hw2lib.pedestrians.svm import (
    DEFAULTS,
    FEATURES,
    LinearSVM,
    Objective,
    SVMParams,
    TrainedSVM,
    balanced_accuracy,
    custom_features,
    get_hog_data,
    identity_features,
    load,
    predict_labels,
    svm_loss,
    toy_data,
    train,
)

__all__ = ["DEFAULTS", "FEATURES", "LinearSVM", "Objective", "SVMParams", "TrainedSVM", "balanced_accuracy",
           "cell_histograms", "custom_features", "descriptor_size", "get_hog_data", "hog", "hog_descriptor",
           "identity_features", "load", "normalize_blocks", "predict_labels", "svm_loss", "toy_data", "train"]
