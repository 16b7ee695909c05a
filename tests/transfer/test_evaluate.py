"""accuracy_by_stratum: hand-built views and classify results whose counts are known by construction."""

import pytest

from hw2lib.transfer.evaluate import accuracy_by_stratum


def _facts(label, width=None, close=False, lookalike=False, hides=0.0):
    return {"label": label, "boxes": {}, "sign_width_px": width, "close_other_sign": close,
            "close_lookalike": lookalike, "occluder_hides": hides}


VIEWS = {
    "test/stop_sign/a.jpg": _facts("stop_sign", 30.0),
    "test/stop_sign/b.jpg": _facts("stop_sign", 49.9, close=True),
    "test/stop_sign/c.jpg": _facts("stop_sign", 120.0, hides=0.2),
    "test/stop_sign/c2.jpg": _facts("stop_sign", 100.0, hides=0.01),  # a box that hides next to nothing
    "test/neg/d.jpg": _facts("neg", close=True, lookalike=True),
    "test/neg/e.jpg": _facts("neg", close=True),
    "test/neg/f.jpg": _facts("neg"),
    "test/pedestrian/g.jpg": _facts("pedestrian", close=True, lookalike=True),
    "train/stop_sign/h.jpg": _facts("stop_sign", 90.0),  # another split: left out
}


def _result(wrong: dict):
    return {"n_images": 8, "misclassified_as": [{"file": f, "predicted": p} for f, p in wrong.items()]}


def test_counts_per_stratum():
    rows = accuracy_by_stratum(_result({"stop_sign/a.jpg": "neg", "neg/d.jpg": "stop_sign",
                                        "pedestrian/g.jpg": "neg"}), VIEWS)
    table = {(r["label"], r["stratum"]): (r["correct"], r["n"], r["called"]) for r in rows}
    assert table == {
        ("stop_sign", "sign 20-50 px"): (1, 2, {"neg": 1}), ("stop_sign", "sign 100-150 px"): (2, 2, {}),
        ("stop_sign", "no sign close up"): (2, 3, {"neg": 1}), ("stop_sign", "close-up other sign"): (1, 1, {}),
        ("stop_sign", "occluder box hides some"): (1, 1, {}),
        ("neg", "no sign close up"): (1, 1, {}), ("neg", "close-up other sign"): (1, 1, {}),
        ("neg", "close-up look-alike"): (0, 1, {"stop_sign": 1}),
        ("pedestrian", "close-up look-alike"): (0, 1, {"neg": 1})}
    assert [r["stratum"] for r in rows if r["label"] == "stop_sign"][:2] == ["sign 20-50 px", "sign 100-150 px"]
    assert all(r["accuracy"] == r["correct"] / r["n"] for r in rows)
    assert [r["width_px"] for r in rows if r["width_px"]] == [[20, 50], [100, 151]]


def test_a_folder_the_views_do_not_describe_is_an_error():
    with pytest.raises(ValueError, match="views.json describes 8 test images, the classified folder held 9"):
        accuracy_by_stratum({"n_images": 9, "misclassified_as": []}, VIEWS)
    with pytest.raises(ValueError, match="misclassified neg/x.jpg not in views.json"):
        accuracy_by_stratum(_result({"neg/x.jpg": "stop_sign"}), VIEWS)
