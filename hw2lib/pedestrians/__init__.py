"""Problem 3: pedestrian detection with HOG features and a soft-margin linear SVM.

    from hw2lib import pedestrians as ped
    cells, descriptor = ped.hog(windows)          # the original's tf_histogram_of_oriented_gradients
    trained = ped.train(x, y, ped.SVMParams())    # the original's svm_estimator.py

Student files: hog.py (the cell histograms) and svm.py (the SVM's score, loss and labels, the custom
toy features, get_hog_data). data.py: the rendered dataset and its loaders (npz, INRIA-style folders).
"""

from hw2lib.lazy import make_lazy

# module -> the public names it defines: imported on first use, so the package's constants come without torch
__getattr__, __all__ = make_lazy(__name__, {
    "hw2lib.pedestrians.hog": ("cell_histograms", "descriptor_size", "hog", "hog_descriptor", "normalize_blocks"),
    "hw2lib.pedestrians.svm": ("DEFAULTS", "FEATURES", "LinearSVM", "Objective", "SVMParams", "TrainedSVM",
                               "balanced_accuracy", "custom_features", "get_hog_data", "identity_features", "load",
                               "predict_labels", "svm_loss", "toy_data", "train"),
})
