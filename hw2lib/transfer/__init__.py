"""Problem 4: transfer learning on a pretrained CNN, sliding-window and convolutional detection, saliency.

The handout's names: `FinalLayer`, `train_step` (retrain.py, the final layer), `brute_force_classification`,
`saliency_map` (detect.py); the rest is given: the EfficientNet-Lite0 backbone, the rendered dataset,
the bottleneck cache, `retrain.retrain` and `detect.detect` (the modules keep those names),
`classify`, `convolutional_classification`, and `load_classifier`
(the API Problem 5's CNN detector node uses, see `hw2lib.transfer.classifier`).
"""

from hw2lib.lazy import make_lazy

# module -> the public names it defines: imported on first use, so the package's constants come without torch
__getattr__, __all__ = make_lazy(__name__, {
    "hw2lib.transfer.backbone": ("BOTTLENECK_DIM", "EfficientNetLite0", "load_backbone", "to_input"),
    "hw2lib.transfer.classifier": ("Classifier", "ModelError", "classify", "load_classifier"),
    "hw2lib.transfer.detect": ("brute_force_classification", "brute_force_windows",
                               "convolutional_classification", "saliency_map"),
    "hw2lib.transfer.images": ("DatasetError", "label_folders", "load_image"),
    "hw2lib.transfer.retrain": ("FinalLayer", "train_step"),
})
