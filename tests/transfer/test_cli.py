"""`hw2 retrain`, `hw2 classify`, `hw2 detect`: JSON figures, any <label>/ folder, clear errors (exit 2)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from hw2lib.cli import main


def hw2(*args):
    return subprocess.run([sys.executable, "-m", "hw2lib.cli", *map(str, args)], capture_output=True, text=True)


def run_json(capsys, *args):
    status = main([*map(str, args), "--json"])
    out = json.loads(capsys.readouterr().out)
    return status, out


@pytest.fixture(scope="module")
def photo_folder(tmp_path_factory):
    """A cats-and-dogs-like folder of two labels in mixed formats: bright warm vs dark cool images."""
    root = tmp_path_factory.mktemp("pets")
    rng = np.random.default_rng(0)
    for label, base in (("cat", (200, 120, 60)), ("dog", (40, 60, 150))):
        (root / label).mkdir()
        for k in range(24):
            image = np.clip(np.array(base) + rng.normal(0, 25, (48 + k, 64, 3)), 0, 255).astype(np.uint8)
            pil = Image.fromarray(image)
            kind = k % 4
            if kind == 0:
                pil.save(root / label / f"{label}{k}.jpg")
            elif kind == 1:
                pil.convert("L").convert("RGB").convert("RGBA").save(root / label / f"{label}{k}.png")
            elif kind == 2:
                pil.convert("CMYK").save(root / label / f"{label}{k}.jpeg")
            else:
                pil.save(root / label / f"{label}{k}.bmp")
    return root


def test_retrain_and_classify_any_label_folder(capsys, photo_folder, tmp_path):
    model = tmp_path / "model"
    status, info = run_json(capsys, "retrain", "--image_dir", photo_folder, "--steps", "200", "--model", model,
                            "--logdir", tmp_path / "logs")
    assert status == 0
    assert set(info) >= {"labels", "n_images", "train_accuracy", "validation_accuracy", "test_accuracy",
                         "bottleneck_dim", "trained_parameters", "seconds"}
    assert info["labels"] == ["cat", "dog"] and info["n_images"] == 48
    assert info["bottleneck_dim"] == 1280 and info["trained_parameters"] == 1280 * 2 + 2
    assert info["train_accuracy"] > 0.9
    assert (model / "labels.txt").read_text().split() == ["cat", "dog"] and (model / "head.pt").exists()
    assert list((tmp_path / "logs" / "train").glob("events.out.tfevents.*"))
    status, out = run_json(capsys, "classify", "--test_image_dir", photo_folder, "--model", model)
    assert status == 0 and out["labels"] == ["cat", "dog"]
    assert np.sum(out["confusion"]) == 48 and out["accuracy"] > 0.9
    assert len(out["misclassified"]) == 48 - np.trace(out["confusion"])
    # a subset of the labels is fine: rows of absent labels are zero
    subset = tmp_path / "subset"
    (subset / "dog").mkdir(parents=True)
    for f in sorted((photo_folder / "dog").iterdir())[:5]:
        (subset / "dog" / f.name).write_bytes(f.read_bytes())
    status, out = run_json(capsys, "classify", "--test_image_dir", subset, "--model", model)
    assert status == 0 and out["confusion"][0] == [0, 0] and sum(out["confusion"][1]) == 5


def test_bad_inputs_are_clear_errors(photo_folder, tmp_path):
    empty = tmp_path / "empty"
    (empty / "cat").mkdir(parents=True)
    (empty / "dog").mkdir()
    one = tmp_path / "one"
    (one / "cat").mkdir(parents=True)
    Image.new("RGB", (8, 8)).save(one / "cat" / "a.png")
    broken = tmp_path / "broken"
    for label in ("cat", "dog"):
        (broken / label).mkdir(parents=True)
        Image.new("RGB", (8, 8)).save(broken / label / "ok.png")
    (broken / "dog" / "truncated.jpg").write_bytes(b"\xff\xd8\xff\xe0 nope")
    cases = [
        (["retrain", "--image_dir", tmp_path / "nowhere"], "nowhere: no such folder"),
        (["retrain", "--image_dir", empty], "no images in label folder 'cat'"),
        (["retrain", "--image_dir", one], "only 1 label"),
        (["retrain", "--image_dir", broken, "--model", tmp_path / "m"], "truncated.jpg: unreadable image"),
        (["retrain", "--image_dir", photo_folder, "--steps", "0"], "--steps 0"),
        (["classify", "--test_image_dir", photo_folder, "--model", tmp_path / "no_model"], "no retrained model"),
        (["detect", "--scheme", "conv", "--image", tmp_path / "none.jpg"], "no such file"),
        (["detect", "--scheme", "brute", "--image", one / "cat" / "a.png", "--grid", "0x3"], "--grid"),
    ]
    for args, message in cases:
        result = hw2(*args)
        assert result.returncode == 2, (args, result.stderr)
        assert message in result.stderr and "Traceback" not in result.stderr, (args, result.stderr)


def test_classify_unknown_label(capsys, quick_model, tmp_path):
    model, _ = quick_model
    (tmp_path / "cat").mkdir()
    Image.new("RGB", (8, 8)).save(tmp_path / "cat" / "a.png")
    assert main(["classify", "--test_image_dir", str(tmp_path), "--model", str(model)]) == 2
    assert "cat unknown to the model" in capsys.readouterr().err


@pytest.mark.parametrize("scheme", ["brute", "conv", "saliency"])
def test_detect_json_and_figure(capsys, quick_model, quick_signs, tmp_path, scheme):
    model, _ = quick_model
    image = sorted(Path(quick_signs, "both").glob("*.jpg"))[0]
    out_png = tmp_path / f"{scheme}.png"
    status, out = run_json(capsys, "detect", "--scheme", scheme, "--image", image, "--model", model, "--out",
                           out_png)
    assert status == 0
    assert set(out) >= {"scheme", "grid", "probabilities", "labels", "top_label", "seconds"}
    assert out["labels"] == ["neg", "pedestrian", "stop_sign"] and out["top_label"] in out["labels"]
    probs = np.array(out["probabilities"])
    expected = {"brute": [8, 8], "conv": [7, 7], "saliency": [224, 224]}[scheme]
    assert out["grid"] == expected
    if scheme != "saliency":
        assert probs.shape == (*expected, 3) and np.allclose(probs.sum(-1), 1, atol=1e-5)
    assert out_png.stat().st_size > 10_000 and out["seconds"] > 0
