"""`hw2 classify --test_image_dir DIR [--model PATH] [--json]`: accuracy and confusion of a retrained model."""

from pathlib import Path

HELP = "classify a test folder of <label>/ subfolders with a retrained model (Problem 4)"


def add_arguments(parser):
    parser.add_argument("--test_image_dir", required=True, type=Path, help="folder of <label>/ subfolders")
    parser.add_argument("--model", type=Path, default=None, help="model folder (default: the last one retrained)")


def run(args) -> dict:
    import torch

    from hw2lib.cli import CommandError
    from hw2lib.transfer.classifier import ModelError, classify
    from hw2lib.transfer.images import DatasetError

    torch.set_num_threads(min(2, torch.get_num_threads()))
    try:
        result = classify(args.test_image_dir, args.model, progress=not args.json)
    except (DatasetError, ModelError) as err:
        raise CommandError(str(err)) from None
    result.pop("misclassified_as")
    return result


def describe(result) -> str:
    labels = result["labels"]
    width = max(len(x) for x in labels) + 2
    lines = [f"accuracy {result['accuracy']:.3f} on {result['n_images']} images (model {result['model']})",
             "confusion (rows true, columns predicted):", " " * width + "".join(f"{x:>{width}}" for x in labels)]
    lines += [f"{x:<{width}}" + "".join(f"{v:>{width}}" for v in row) for x, row in zip(labels, result["confusion"],
                                                                                       strict=True)]
    if result["misclassified"]:
        lines.append(f"misclassified ({len(result['misclassified'])}): " + ", ".join(result["misclassified"][:10])
                     + (" ..." if len(result["misclassified"]) > 10 else ""))
    return "\n".join(lines)
