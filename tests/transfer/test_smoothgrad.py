"""SmoothGrad and the in-box ratio, against maps and boxes whose answers are known."""

import numpy as np
import pytest
import torch

from hw2lib.transfer import smoothgrad as sg


def test_noisy_copies_are_seeded_clipped_and_have_the_asked_spread():
    image = np.full((40, 30, 3), 128, np.uint8)
    image[0, 0] = 0
    image[0, 1] = 255  # value range 255: sigma = 0.1 * 255
    copies = sg.noisy_copies(image, 20, noise_level=0.1, seed=3)
    assert copies.shape == (20, 40, 30, 3) and copies.dtype == np.uint8
    assert np.array_equal(copies, sg.noisy_copies(image, 20, noise_level=0.1, seed=3))
    assert not np.array_equal(copies, sg.noisy_copies(image, 20, noise_level=0.1, seed=4))
    middle = copies[:, 10:, :, :].astype(float) - 128  # far from the clip limits
    assert abs(middle.std() - 25.5) < 0.5 and abs(middle.mean()) < 0.3


def test_smoothgrad_is_the_mean_of_the_function_over_the_noisy_copies():
    rng = np.random.default_rng(0)
    image = rng.integers(60, 200, (16, 16, 3), dtype=np.uint8)
    calls = []

    def red_channel(clf, im):  # a stand-in saliency function: its map is the image's red channel
        calls.append(im.copy())
        return im[..., 0].astype(np.float64), 0

    smooth = sg.smoothgrad(red_channel, None, image, n=12, noise_level=0.05, seed=1)
    copies = sg.noisy_copies(image, 12, noise_level=0.05, seed=1)
    assert len(calls) == 12 and all(np.array_equal(c, k) for c, k in zip(calls, copies, strict=True))
    assert np.allclose(smooth, copies[..., 0].mean(axis=0))
    assert np.abs(smooth - image[..., 0]).mean() < 3  # the noise averages out


def test_in_box_ratio_of_a_uniform_map_is_one_and_of_a_map_on_the_box_its_inverse_share():
    shape = (300, 300, 3)
    box = [60, 90, 120, 150]  # 60 x 60 px of 300 x 300: a share of 0.04
    assert sg.box_share(box, shape) == pytest.approx(0.04)
    assert sg.in_box_ratio(np.ones((224, 224)), box, shape) == pytest.approx(1.0, abs=1e-6)
    on_box = np.zeros((300, 300))
    on_box[90:150, 60:120] = 1.0
    assert sg.in_box_ratio(on_box, box, shape) == pytest.approx(25.0)
    off_box = 1.0 - on_box
    assert sg.in_box_ratio(off_box, box, shape) == pytest.approx(0.0)


def test_box_share_clips_to_the_image():
    assert sg.box_share([-50, -50, 50, 50], (100, 100)) == pytest.approx(0.25)
    assert sg.box_share([200, 200, 300, 300], (100, 100)) == 0.0


def test_class_view_has_the_one_logit_of_its_class():
    from hw2lib.transfer.classifier import Classifier

    torch.manual_seed(0)
    W, b = torch.randn(1280, 3), torch.randn(3)
    clf = Classifier.__new__(Classifier)
    clf.W, clf.b, clf.labels, clf.path, clf.net = W, b, ["neg", "pedestrian", "stop_sign"], None, None
    view = sg.class_view(clf, "stop_sign")
    features = torch.randn(5, 1280)
    assert view.labels == ["stop_sign"]
    assert torch.allclose(view.logits_of_features(features)[:, 0], features @ W[:, 2] + b[2], atol=1e-4)
    assert clf.W.shape == (1280, 3)  # the classifier itself is unchanged


def test_smoothgrad_of_the_stop_sign_saliency_sits_on_the_sign(quick_model, quick_signs):
    """On the quick set's both/ scenes, SmoothGrad of the stop sign's gradient saliency puts more than
    the box's share of the map inside the renderer's box of the sign (1 would be a map spread evenly)."""
    from pathlib import Path

    from hw2lib.transfer import load_classifier, load_image, saliency_map
    from hw2lib.transfer.data import read_boxes

    model, _ = quick_model
    view = sg.class_view(load_classifier(model), "stop_sign")
    ratios = []
    for k, path in enumerate(sorted((Path(quick_signs) / "both").glob("*.jpg"))[:3]):
        image, box = load_image(path), read_boxes(path.with_suffix(".json"))["stop_sign"]
        ratios.append(sg.in_box_ratio(sg.smoothgrad(saliency_map, view, image, n=8, seed=k), box, image.shape))
    assert np.mean(ratios) > 1.5, ratios
