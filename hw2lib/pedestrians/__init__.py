"""Problem 3: pedestrian detection with HOG features and a soft-margin linear SVM.

    from hw2lib import pedestrians as ped
    cells, descriptor = ped.hog(windows)          # the original's tf_histogram_of_oriented_gradients
    trained = ped.train(x, y, ped.SVMParams())    # the original's svm_estimator.py

Student files: hog.py (the cell histograms) and svm.py (the SVM's score, loss and labels, the custom
toy features, get_hog_data). data.py: the rendered dataset and its loaders (npz, INRIA-style folders).
"""

import importlib
import sys
import types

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


class _Package(types.ModuleType):
    """This package, whose `hog` stays the function of hog.py: importing a submodule sets a package
    attribute of its name, which would hide the function behind the module of the same name."""

    def __setattr__(self, name, value):
        if name == "hog" and isinstance(value, types.ModuleType):
            self.__dict__.pop(name, None)   # `hog` keeps resolving through __getattr__, to the function
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


def __getattr__(name):
    """A name of `_LAZY` or a submodule, imported on first use."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    try:
        return importlib.import_module(f"{__name__}.{name}")
    except ModuleNotFoundError as err:
        if err.name != f"{__name__}.{name}":
            raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["DEFAULTS", "FEATURES", "LinearSVM", "Objective", "SVMParams", "TrainedSVM", "balanced_accuracy",
           "cell_histograms", "custom_features", "descriptor_size", "get_hog_data", "hog", "hog_descriptor",
           "identity_features", "load", "normalize_blocks", "predict_labels", "svm_loss", "toy_data", "train"]
