"""Problem 4: transfer learning on a pretrained CNN, sliding-window and convolutional detection, saliency.

The handout's names: `FinalLayer`, `train_step` (retrain.py, the final layer), `brute_force_classification`,
`saliency_map` (detect.py); the rest is given: the EfficientNet-Lite0 backbone, the rendered dataset,
the bottleneck cache, `retrain.retrain` and `detect.detect` (the modules keep those names),
`classify`, `convolutional_classification`, and `load_classifier`
(the API Problem 5's CNN detector node uses, see `hw2lib.transfer.classifier`).
"""

from hw2lib.lazy import make_lazy

_LAZY = {  # name -> module: imported on first use, so the package's constants come without torch
    "BOTTLENECK_DIM": "hw2lib.transfer.backbone", "EfficientNetLite0": "hw2lib.transfer.backbone",
    "load_backbone": "hw2lib.transfer.backbone", "to_input": "hw2lib.transfer.backbone",
    "Classifier": "hw2lib.transfer.classifier", "ModelError": "hw2lib.transfer.classifier",
    "classify": "hw2lib.transfer.classifier", "load_classifier": "hw2lib.transfer.classifier",
    "brute_force_classification": "hw2lib.transfer.detect", "brute_force_windows": "hw2lib.transfer.detect",
    "convolutional_classification": "hw2lib.transfer.detect", "saliency_map": "hw2lib.transfer.detect",
    "DatasetError": "hw2lib.transfer.images", "label_folders": "hw2lib.transfer.images",
    "load_image": "hw2lib.transfer.images", "FinalLayer": "hw2lib.transfer.retrain",
    "train_step": "hw2lib.transfer.retrain"
}

__getattr__ = make_lazy(__name__, _LAZY)


__all__ = ["BOTTLENECK_DIM", "Classifier", "DatasetError", "EfficientNetLite0", "FinalLayer", "ModelError",
           "brute_force_classification", "brute_force_windows", "classify", "convolutional_classification",
           "label_folders", "load_backbone", "load_classifier", "load_image", "saliency_map", "to_input",
           "train_step"]
