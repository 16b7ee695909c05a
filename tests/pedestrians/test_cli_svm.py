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
    assert result["test_data"] == str(other) and result["test_size"] == 40 and result["feature"] == "hog:original"
    saved = np.load(result["misclassified_file"])
    assert saved.tolist() == result["misclassified"]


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
    import hw2lib.paths

    monkeypatch.setattr(hw2lib.paths, "GENERATED_DIR", tmp_path / "empty")
    assert "hw2 data pedestrians" in _error(capsys, "--type", "hog")


def test_unsolved_student_part_is_a_clear_error(capsys, monkeypatch, tmp_path):
    from hw2lib.pedestrians import svm

    def stub(*args, **kwargs):
        raise NotImplementedError("P3 (iv): map x (N, 2) to features")

    monkeypatch.setitem(svm.FEATURES, "custom", stub)
    err = _error(capsys, "--type", "toy", "--feature", "custom", "--steps", "10", "--logdir", str(tmp_path))
    assert "P3 (iv)" in err


@pytest.mark.parametrize("flag", ["--type", "--feature", "--hog"])
def test_help_names_every_flag(capsys, flag):
    with pytest.raises(SystemExit):
        main(["svm", "--help"])
    assert flag in capsys.readouterr().out
