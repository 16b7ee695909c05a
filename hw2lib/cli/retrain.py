"""`hw2 retrain --image_dir DIR [--steps 1000] [--logdir DIR] [--model PATH] [--json]` (TF retrain.py's defaults)."""

from pathlib import Path

HELP = "retrain the final layer of EfficientNet-Lite0 on an image folder of <label>/ subfolders (Problem 4)"


# The defaults of hw2lib.transfer.retrain (TF retrain.py's), written out so that building the parser does
# not import torch (a Ctrl-C at start-up is then already a clean one; tests/test_bad_input.py checks they agree).
STEPS, LEARNING_RATE, TRAIN_BATCH_SIZE = 1000, 0.01, 100


def default_model_dir() -> Path:
    from hw2lib.paths import GENERATED_DIR

    return GENERATED_DIR / "retrain" / "model"


def add_arguments(parser):
    DEFAULT_MODEL_DIR = default_model_dir()
    parser.add_argument("--image_dir", required=True, type=Path, help="folder of <label>/ subfolders of images")
    parser.add_argument("--steps", type=int, default=STEPS, help="training steps")
    parser.add_argument("--learning_rate", type=float, default=LEARNING_RATE, help="gradient-descent step size")
    parser.add_argument("--train_batch_size", type=int, default=TRAIN_BATCH_SIZE, help="bottlenecks per step")
    parser.add_argument("--logdir", type=Path, default=None, help="TensorBoard log folder (default: MODEL/logs)")
    parser.add_argument("--model", type=Path, default=DEFAULT_MODEL_DIR,
                        help="folder to save the final layer (head.pt) and labels.txt in")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the initial weights and batches")


MAX_STEPS = 1_000_000
MAX_BATCH = 10_000  # a batch of 10 000 bottlenecks is 51 MB
MAX_LEARNING_RATE = 1000.0


def check_args(args) -> None:
    """Every argument checked before anything is read or written (one line naming the flag)."""
    from hw2lib import safe_io
    from hw2lib.cli import check_count, check_number, check_seed

    check_count(args.steps, "--steps", MAX_STEPS)
    check_count(args.train_batch_size, "--train_batch_size", MAX_BATCH)
    check_number(args.learning_rate, "--learning_rate", 0.0, MAX_LEARNING_RATE)
    check_seed(args.seed)
    inputs = {"--image_dir": args.image_dir}
    safe_io.check_output_path(args.model, "--model", folder=True, make_parents=True, not_inside=inputs)
    safe_io.check_output_path(args.logdir if args.logdir is not None else args.model / "logs",
                              "--logdir" if args.logdir is not None else "--model (its logs/)", folder=True,
                              make_parents=True, not_inside=inputs)


def run(args) -> dict:
    from hw2lib.cli import CommandError
    from hw2lib.transfer.classifier import ModelError
    from hw2lib.transfer.images import DatasetError

    check_args(args)
    import torch

    from hw2lib.transfer.retrain import retrain

    torch.set_num_threads(min(2, torch.get_num_threads()))
    try:
        info = retrain(args.image_dir, args.steps, args.learning_rate, args.train_batch_size, args.logdir,
                       args.model, args.seed, progress=not args.json)
    except (DatasetError, ModelError) as err:
        raise CommandError(str(err)) from None
    info.pop("curves")
    return info


def describe(result) -> str:
    return (f"retrained the final layer ({result['trained_parameters']} parameters on the {result['bottleneck_dim']}-d "
            f"bottleneck) on {result['n_images']} images of {', '.join(result['labels'])}\n"
            f"accuracy: train {result['train_accuracy']:.3f}, validation {result['validation_accuracy']:.3f}, "
            f"test {result['test_accuracy']:.3f} ({result['seconds']:.1f} s)\n"
            f"model: {result['model']}   TensorBoard: tensorboard --logdir {result['logdir']}")
