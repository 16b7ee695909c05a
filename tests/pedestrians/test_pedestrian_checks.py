"""Problem 3's checks pass on the solution and catch planted mistakes with a hint."""

import importlib

import pytest
import torch

from hw2lib.handout import CheckFailed, verify
from hw2lib.pedestrians import checks, svm

hog = importlib.import_module("hw2lib.pedestrians.hog")  # the module (the package's `hog` is the function)


@pytest.mark.parametrize("part", ["P3 (iii) score", "P3 (iii) loss", "P3 (iii) labels", "P3 (iv) features",
                                  "P3 (v) hog", "P3 (vi) get_hog_data"])
def test_solution_passes(part, capsys):
    verify(part)
    assert capsys.readouterr().out.startswith(f"\u2713 {part}: ")


def test_plain_norm_instead_of_squared_is_caught(monkeypatch):
    def wrong(y_est, y, W, lam):
        hinge = torch.clamp(1 - y * y_est, min=0).mean()
        return hinge + lam * W.norm(), hinge

    monkeypatch.setattr(svm, "svm_loss", wrong)
    with pytest.raises(CheckFailed, match="squared norm"):
        checks.check_loss()


def test_identity_as_custom_features_is_caught(monkeypatch):
    monkeypatch.setattr(svm, "custom_features", svm.identity_features)
    with pytest.raises(CheckFailed, match="true \\(noise-free\\) boundary"):
        checks.check_features()


def test_hard_binning_or_swapped_axes_is_caught(monkeypatch):
    solution = hog.cell_histograms
    monkeypatch.setattr(hog, "cell_histograms", lambda x, *a, **k: solution(x, interpolate=False))
    with pytest.raises(CheckFailed, match="split linearly"):
        checks.check_hog()
    # theta from the row axis (the original's swapped kernels): the same as HOG of the transposed window
    monkeypatch.setattr(hog, "cell_histograms", lambda x, *a, **k: solution(hog.as_batch(x).transpose(1, 2),
                                                                            *a, **k).transpose(1, 2))
    with pytest.raises(CheckFailed):
        checks.check_hog()


def test_stub_is_not_yet(monkeypatch):
    def stub(*args, **kwargs):
        raise NotImplementedError("P3 (v): compute the cell histograms")

    monkeypatch.setattr(hog, "cell_histograms", stub)
    with pytest.raises(NotImplementedError, match="P3 \\(v\\)"):
        checks.check_hog()
