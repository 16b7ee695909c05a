"""Retraining as TF's retrain.py: the hash split, the final layer, the cache, the saved model, the checks."""

import numpy as np
import pytest
import torch

import hw2lib.transfer.checks  # noqa: F401  (registers the P4 checks)
from hw2lib.handout.checks import REGISTRY
from hw2lib.transfer import bottlenecks as bn
from hw2lib.transfer import retrain as rt


def test_which_set_is_stable_and_about_10_10_80():
    names = [f"img{k}.jpg" for k in range(5000)]
    sets = [rt.which_set(n) for n in names]
    assert sets == [rt.which_set(n) for n in names]
    share = {s: sets.count(s) / len(sets) for s in ("training", "validation", "testing")}
    assert abs(share["validation"] - 0.1) < 0.02 and abs(share["testing"] - 0.1) < 0.02
    # files named <scene>_nohash_<view> stay together
    assert len({rt.which_set(f"scene7_nohash_{v}.jpg") for v in range(20)}) == 1


def test_balanced_batches_draw_each_label_equally():
    y = np.r_[np.zeros(900, int), np.ones(100, int)]
    batch = rt._balanced_batch(np.random.default_rng(0), y, 2, 4000)
    assert abs(np.mean(y[batch]) - 0.5) < 0.03


def test_quick_model(quick_model, quick_signs):
    model, info = quick_model
    assert info["bottleneck_dim"] == 1280 and info["trained_parameters"] == 3 * 1280 + 3
    assert info["labels"] == ["neg", "pedestrian", "stop_sign"]
    assert info["train_accuracy"] > 0.8  # 1000 steps on the quick set
    curves = info["curves"]
    assert curves["step"][0] == 0 and curves["step"][-1] == 999 and len(curves["step"]) == 101
    assert curves["cross_entropy"][-1] < curves["cross_entropy"][0]
    assert (model / "labels.txt").read_text().split() == info["labels"]
    saved = torch.load(model / "head.pt", weights_only=True)
    assert saved["W"].shape == (1280, 3) and saved["model_key"] == bn.model_key()


def test_same_seed_same_model(quick_signs, tmp_path):
    a = rt.retrain(f"{quick_signs}/train", steps=50, model_dir=tmp_path / "a", progress=False)
    b = rt.retrain(f"{quick_signs}/train", steps=50, model_dir=tmp_path / "b", progress=False)
    wa, wb = (torch.load(tmp_path / m / "head.pt", weights_only=True)["W"] for m in "ab")
    assert torch.equal(wa, wb) and a["curves"] == b["curves"]


def test_bottleneck_cache_is_keyed_by_content(tmp_path, monkeypatch, quick_signs):
    from pathlib import Path

    monkeypatch.setenv("HW2_BOTTLENECK_CACHE", str(tmp_path / "cache"))
    src = sorted(Path(quick_signs, "train", "stop_sign").glob("*.jpg"))[:2]
    copy = tmp_path / "renamed.jpg"
    copy.write_bytes(src[0].read_bytes())
    first = bn.bottlenecks(src, progress=False)
    assert len(list((tmp_path / "cache" / bn.model_key()).glob("*.npy"))) == 2
    again = bn.bottlenecks([copy, src[1]], progress=False)  # same bytes, other name: a cache hit
    assert len(list((tmp_path / "cache" / bn.model_key()).glob("*.npy"))) == 2
    np.testing.assert_array_equal(first, again)
    from hw2lib.transfer.images import load_image

    np.testing.assert_allclose(bn.compute([load_image(src[0])])[0], first[0], atol=1e-5)


@pytest.mark.parametrize("part", sorted(p for p in REGISTRY if p.startswith("P4")))
def test_checks_pass_on_the_solution(part):
    for c in REGISTRY[part]:
        assert c.func()


def test_hw2_retrain_trains_through_the_student_layer_and_step(quick_signs, tmp_path, monkeypatch, capsys):
    """`hw2 retrain` is FinalLayer.forward and train_step (P4 (ii)): breaking either changes what it saves."""
    import json

    from hw2lib.cli import main

    def retrain(name):
        argv = ["retrain", "--image_dir", f"{quick_signs}/train", "--steps", "30", "--model", str(tmp_path / name),
                "--json"]
        assert main(argv) == 0
        info = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
        return info, torch.load(tmp_path / name / "head.pt", weights_only=True)

    intact, head = retrain("intact")
    assert head["b"].abs().max() > 0 and intact["train_accuracy"] > 0.5

    def no_step(layer, x, y, learning_rate):  # a step that computes the loss and changes nothing
        with torch.no_grad():
            logits = layer(x)
        return float(torch.nn.functional.cross_entropy(logits, y)), float((logits.argmax(1) == y).float().mean())

    with monkeypatch.context() as m:
        m.setattr(rt, "train_step", no_step)
        _, frozen = retrain("no_step")
    torch.manual_seed(0)
    initial = rt.FinalLayer(1280, 3)  # what train_final_layer starts from (seeded the same way)
    assert torch.equal(frozen["W"], initial.W.detach()) and not frozen["b"].any()
    assert not torch.equal(head["W"], initial.W.detach())

    with monkeypatch.context() as m:
        m.setattr(rt.FinalLayer, "forward", lambda self, x: x @ self.W - self.b)  # the bias's sign flipped
        _, flipped = retrain("flipped")
    # the same logits all along with b -> -b: the same W, and the saved b is the negative of the intact one
    torch.testing.assert_close(flipped["W"], head["W"])
    torch.testing.assert_close(flipped["b"], -head["b"])
