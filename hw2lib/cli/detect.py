"""`hw2 detect --scheme brute|conv|saliency --image PATH [--model PATH] [--out PNG] [--json]`."""

from pathlib import Path

HELP = "where is each class in an image: brute-force windows, the convolutional grid, or a saliency map (Problem 4)"


def add_arguments(parser):
    parser.add_argument("--scheme", required=True, choices=["brute", "conv", "saliency"],
                        help="brute: nH x nW padded windows; conv: the final layer on the 7x7 grid; saliency: "
                             "max_c |dS/dI| of the top class")
    parser.add_argument("--image", required=True, type=Path, help="image file")
    parser.add_argument("--model", type=Path, default=None, help="model folder (default: the last one retrained)")
    parser.add_argument("--grid", default="8x8", help="nHxnW of the brute-force windows")
    parser.add_argument("--out", type=Path, default=None,
                        help="figure (.png, .pdf or .svg) of the heatmaps overlaid, one panel per class")


MAX_WINDOWS = 1024  # nH x nW of the brute-force grid (32 x 32): the windows (224 x 224 x 3 each, 154 MB) are stacked


def _grid(text):
    from hw2lib.cli import CommandError

    try:
        nH, nW = (int(v) for v in text.lower().split("x"))
    except ValueError:
        nH = nW = 0
    if nH < 1 or nW < 1:
        raise CommandError(f"--grid {text!r}: expected nHxnW with positive integers, e.g. 8x8")
    if nH * nW > MAX_WINDOWS:
        raise CommandError(f"--grid {text!r}: {nH * nW} windows, at most {MAX_WINDOWS} (e.g. 32x32); each is a "
                           "forward pass of the network")
    return nH, nW


def run(args) -> dict:
    from hw2lib import safe_io
    from hw2lib.cli import CommandError

    nH, nW = _grid(args.grid)
    if args.out is not None:
        safe_io.check_output_path(args.out, "--out", (".png", ".pdf", ".svg"), not_inside={"--image": args.image})
    import torch

    from hw2lib.transfer.classifier import ModelError, load_classifier
    from hw2lib.transfer.detect import detect
    from hw2lib.transfer.images import DatasetError, load_image

    torch.set_num_threads(min(2, torch.get_num_threads()))
    if not args.image.is_file():
        raise CommandError(f"--image {args.image}: no such file")
    try:
        image = load_image(args.image)
        clf = load_classifier(args.model)
    except (DatasetError, ModelError) as err:
        raise CommandError(str(err)) from None
    result = detect(clf, image, args.scheme, nH, nW)
    saliency = result.pop("saliency", None)
    if args.out is not None:
        import numpy as np

        from hw2lib.transfer import plots

        if saliency is not None:
            fig = plots.saliency_figure(image, saliency, result["top_label"])
        else:
            fig = plots.heatmaps_figure(image, np.array(result["probabilities"]), result["labels"],
                                        f"{args.scheme} {result['grid'][0]}x{result['grid'][1]}")
        safe_io.save_figure(fig, args.out, dpi=100, bbox_inches="tight")
        result["out"] = str(args.out)
    result["image"] = str(args.image)
    return result


def describe(result) -> str:
    lines = [f"{result['scheme']} on {result['image']}: top label {result['top_label']} "
             f"({result['seconds'] * 1000:.0f} ms, grid {result['grid'][0]}x{result['grid'][1]})"]
    if result["scheme"] != "saliency":
        import numpy as np

        probs = np.array(result["probabilities"])
        for k, label in enumerate(result["labels"]):
            i, j = np.unravel_index(probs[..., k].argmax(), probs.shape[:2])
            lines.append(f"  {label:<12} max {probs[i, j, k]:.2f} at cell (row {i}, col {j})")
    if "out" in result:
        lines.append(f"figure: {result['out']}")
    return "\n".join(lines)
