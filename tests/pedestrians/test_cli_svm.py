"""`hw2 svm`: JSON figures, saved plot and misclassified indices, one-line errors with exit status 2."""

import json

import numpy as np
import pytest

from hw2lib.cli import main


def run(capsys, *argv):
    status = main(["svm", *argv, "--json"])
    out = capsys.readouterr()
    return status, json.loads(out.out.strip().splitlines()[-1]), out.err


KEYS = {"type", "feature", "train_accuracy", "eval_accuracy", "test_accuracy", "test_balanced_accuracy", "test_data",
        "lambda", "lr", "steps", "seconds", "misclassified"}


def test_toy_custom(capsys, tmp_path):
    status, result, _ = run(capsys, "--type", "toy", "--feature", "custom", "--steps", "3000",
                            "--logdir", str(tmp_path), "--plot", str(tmp_path / "toy.png"))
    assert status == 0 and KEYS <= set(result)
    assert result["feature"] == "custom" and result["steps"] == 3000 and result["test_data"] == "toy"
    assert result["test_accuracy"] > 0.9
    assert len(result["misclassified"]) == round((1 - result["test_accuracy"]) * 1000)
    assert (tmp_path / "toy.png").stat().st_size > 10_000 and (tmp_path / "model.pt").exists()


def test_hog_with_separate_test_data(capsys, tmp_path, window_npz, window_set):
    other = tmp_path / "other.npz"
    np.savez(other, **{k: v[:20] for k, v in window_set.items()})
    status, result, _ = run(capsys, "--type", "hog", "--data", str(window_npz), "--test-data", str(other),
                            "--steps", "2000", "--logdir", str(tmp_path / "log"))
    assert status == 0 and KEYS <= set(result)
    # a model trained on --data has seen none of --test-data's windows: all three of its splits are tested
    assert result["test_data"] == f"{other} (all three splits)" and result["test_size"] == 120
    assert result["feature"] == "hog:original" and result["gradient"] == "autograd"
    saved = np.load(result["misclassified_file"])
    assert saved.tolist() == result["misclassified"]
    # lambda and the threshold were chosen on --data's eval split, one row per lambda of the grid
    table = result["selection"]["table"]
    assert result["selection"]["source"] == f"{window_npz} (eval split)" and len(table) == 5
    best = max(row["select_balanced_accuracy"] for row in table)
    chosen = next(row for row in table if row["lambda"] == result["lambda"])
    assert chosen["select_balanced_accuracy"] == best and chosen["threshold"] == result["threshold"]
    status, only_test, _ = run(capsys, "--type", "hog", "--data", str(window_npz), "--test-data", str(other),
                               "--test-split", "test", "--lam", "1e-3", "--steps", "2000", "--logdir",
                               str(tmp_path / "log2"))
    assert status == 0 and only_test["test_size"] == 40 and only_test["lambda"] == 1e-3
    assert len(only_test["selection"]["table"]) == 1


def test_breaking_the_student_loss_changes_what_hw2_svm_reports(capsys, tmp_path, monkeypatch):
    from hw2lib.pedestrians import svm

    argv = ("--type", "toy", "--feature", "custom", "--steps", "3000", "--logdir", str(tmp_path),
            "--plot", str(tmp_path / "toy.png"))
    status, intact, _ = run(capsys, *argv)
    assert status == 0 and intact["test_accuracy"] > 0.9

    def no_hinge(y_est, y, W, lam):  # the hinge term dropped: only lambda ||W||^2 is left to minimise
        hinge = 0.0 * y_est.sum()
        return hinge + lam * W.square().sum(), hinge

    monkeypatch.setattr(svm, "svm_loss", no_hinge)
    status, broken, _ = run(capsys, *argv)
    assert status == 0 and broken["test_accuracy"] < 0.8 < intact["test_accuracy"]
    # the hand-written subgradient does not read svm_loss: it is only behind --gradient hand-written
    status, hand, _ = run(capsys, *argv, "--gradient", "hand-written")
    assert status == 0 and hand["gradient"] == "hand-written"
    assert abs(hand["test_accuracy"] - intact["test_accuracy"]) <= 0.002


def test_breaking_the_student_hog_changes_what_hw2_svm_reports(capsys, tmp_path, monkeypatch, window_npz):
    import sys

    import torch

    import hw2lib.pedestrians.hog  # noqa: F401  (the module, which hw2lib.pedestrians.hog the function hides)

    argv = ("--type", "hog", "--data", str(window_npz), "--steps", "1000", "--lam", "1e-3", "--logdir", str(tmp_path))
    status, intact, _ = run(capsys, *argv)
    status_table, table, _ = run(capsys, *argv, "--hog-engine", "table")
    assert status == status_table == 0 and intact["hog_engine"] == "plain" and table["hog_engine"] == "table"
    assert intact["test_balanced_accuracy"] > 0.85
    assert table["test_accuracy"] == pytest.approx(intact["test_accuracy"], abs=1.5 / intact["test_size"])

    def no_votes(images, pixels_in_cell=8, n_angle_bins=9, interpolate=True):  # every cell histogram empty
        x = torch.as_tensor(np.asarray(images))
        return torch.zeros(len(x), x.shape[1] // pixels_in_cell, x.shape[2] // pixels_in_cell, n_angle_bins)

    monkeypatch.setattr(sys.modules["hw2lib.pedestrians.hog"], "cell_histograms", no_votes)
    status, broken, _ = run(capsys, *argv)
    assert status == 0 and broken["test_balanced_accuracy"] == 0.5  # no features: one label for every window
    status, engine, _ = run(capsys, *argv, "--hog-engine", "table")  # the engine does not call the student's code
    assert status == 0 and engine["test_accuracy"] == table["test_accuracy"]


def test_dalal_triggs_variant(capsys, tmp_path, window_npz):
    status, result, _ = run(capsys, "--type", "hog", "--hog", "dalal-triggs", "--data", str(window_npz),
                            "--steps", "500", "--logdir", str(tmp_path))
    assert status == 0 and result["feature"] == "hog:dalal-triggs" and result["test_accuracy"] > 0.8


def _error(capsys, *argv):
    status = main(["svm", *argv])
    err = capsys.readouterr().err.strip()
    assert status == 2 and len(err.splitlines()) == 1, err
    return err


def test_bad_input_is_one_line_exit_2(capsys, tmp_path, window_set, monkeypatch):
    assert "no such file" in _error(capsys, "--type", "hog", "--data", str(tmp_path / "absent.npz"))
    partial = tmp_path / "partial.npz"
    np.savez(partial, train_pos=window_set["train_pos"][:3])
    assert "missing key(s) train_neg" in _error(capsys, "--type", "hog", "--data", str(partial))
    floats = tmp_path / "floats.npz"
    np.savez(floats, **{k: v[:3].astype(np.float32) for k, v in window_set.items()})
    assert "expected uint8" in _error(capsys, "--type", "hog", "--data", str(floats))
    junk = tmp_path / "junk.npz"
    junk.write_text("not a zip")
    assert "not a readable npz" in _error(capsys, "--type", "hog", "--data", str(junk))
    assert "--type hog" in _error(capsys, "--type", "toy", "--data", str(partial))
    assert "--steps" in _error(capsys, "--type", "toy", "--steps", "0")
    assert "--test-data" in _error(capsys, "--type", "hog", "--data", str(partial), "--test-split", "test")
    full = tmp_path / "full.npz"
    np.savez(full, **{k: v[:4] for k, v in window_set.items()})
    assert "is the training set" in _error(capsys, "--type", "hog", "--data", str(full), "--test-data", str(full))
    import hw2lib.paths

    monkeypatch.setattr(hw2lib.paths, "GENERATED_DIR", tmp_path / "empty")
    assert "hw2 data pedestrians" in _error(capsys, "--type", "hog")
    # a rendered set without its selection split, or with one of another seed: lambda cannot be chosen
    from hw2lib.pedestrians import data

    (tmp_path / "empty").mkdir()
    rendered = tmp_path / "empty" / "pedestrian_dataset.npz"
    data.save_npz({k: v[:4] for k, v in window_set.items()}, rendered, data._meta(0, 1.0, 2))
    assert "pedestrian_dataset_selection.npz: no such file" in _error(capsys, "--type", "hog")
    data.save_selection(window_set["eval_pos"][:4], window_set["eval_neg"][:4], data.selection_path(rendered),
                        data.selection_meta(5, 1.0, 2))
    assert "was not rendered for pedestrian_dataset.npz" in _error(capsys, "--type", "hog")


def test_a_loss_without_gradient_is_a_one_line_error(capsys, monkeypatch, tmp_path):
    import torch

    from hw2lib.pedestrians import svm

    def numpy_loss(y_est, y, W, lam):  # computed outside torch: autograd cannot train it
        hinge = torch.tensor(float(np.mean(np.maximum(0, 1 - (y * y_est).detach().numpy()))))
        return hinge + lam * float(W.detach().square().sum()), hinge

    monkeypatch.setattr(svm, "svm_loss", numpy_loss)
    err = _error(capsys, "--type", "toy", "--steps", "10", "--logdir", str(tmp_path))
    assert "torch expression of W and b" in err


def test_unsolved_student_part_is_a_clear_error(capsys, monkeypatch, tmp_path):
    from hw2lib.pedestrians import svm

    def stub(*args, **kwargs):
        raise NotImplementedError("P3 (iv): map x (N, 2) to features")

    monkeypatch.setitem(svm.FEATURES, "custom", stub)
    err = _error(capsys, "--type", "toy", "--feature", "custom", "--steps", "10", "--logdir", str(tmp_path))
    assert "P3 (iv)" in err


@pytest.mark.parametrize("flag", ["--type", "--feature", "--hog", "--hog-engine", "--gradient", "--test-split"])
def test_help_names_every_flag(capsys, flag):
    with pytest.raises(SystemExit):
        main(["svm", "--help"])
    assert flag in capsys.readouterr().out
