"""Problem 4: transfer learning on a pretrained CNN, sliding-window and convolutional detection, saliency.

The handout's names: `FinalLayer`, `train_step` (retrain.py, the final layer), `brute_force_classification`,
`saliency_map` (detect.py); the rest is given: the EfficientNet-Lite0 backbone, the rendered dataset,
the bottleneck cache, `retrain.retrain` and `detect.detect` (the modules keep those names),
`classify`, `convolutional_classification`, and `load_classifier`
(the API Problem 5's CNN detector node uses, see `hw2lib.transfer.classifier`).
"""

from hw2lib.transfer.backbone import BOTTLENECK_DIM, EfficientNetLite0, load_backbone, to_input
from hw2lib.transfer.classifier import Classifier, ModelError, classify, load_classifier
from hw2lib.transfer.detect import (
    brute_force_classification,
    brute_force_windows,
    convolutional_classification,
    saliency_map,
)
from hw2lib.transfer.images import DatasetError, label_folders, load_image
from hw2lib.transfer.retrain import FinalLayer, train_step

__all__ = ["BOTTLENECK_DIM", "Classifier", "DatasetError", "EfficientNetLite0", "FinalLayer", "ModelError",
           "brute_force_classification", "brute_force_windows", "classify", "convolutional_classification",
           "label_folders", "load_backbone", "load_classifier", "load_image", "saliency_map", "to_input",
           "train_step"]
