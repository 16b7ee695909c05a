"""Shared fixtures of the Problem 4 tests: the quick rendered set and a head retrained on it."""

import pytest
import torch

torch.set_num_threads(min(2, torch.get_num_threads()))


@pytest.fixture(scope="session")
def quick_signs():
    """The quick rendered set (seed 0), generated once and cached in data/generated/signs-quick."""
    from hw2lib.datasets.stop_signs import write_signs

    return write_signs(seed=0, size="quick")["dir"]


@pytest.fixture(scope="session")
def quick_model(quick_signs, tmp_path_factory):
    """A head retrained on the quick set with the defaults (1000 steps), in a temporary model folder."""
    from hw2lib.transfer.retrain import retrain

    model = tmp_path_factory.mktemp("model")
    info = retrain(f"{quick_signs}/train", model_dir=model, progress=False)
    return model, info
