"""`hw2 svm --type toy|hog`: the soft-margin linear SVM of Problem 3 on the toy data or on HOG windows."""

from pathlib import Path

HELP = "train the soft-margin linear SVM of Problem 3 on the toy data or on HOG features of pedestrian windows"


def add_arguments(parser):
    parser.add_argument("--type", required=True, choices=["toy", "hog"],
                        help="toy: 2-D points with a quadratic boundary; hog: HOG descriptors of pedestrian windows")
    parser.add_argument("--feature", choices=["identity", "custom"], default="identity",
                        help="toy features: x itself, or the custom features of part (iv)")
    parser.add_argument("--hog", choices=["original", "dalal-triggs"], default="original",
                        help="HOG variant: the original's 1152-d (1-cell blocks, L2) or Dalal-Triggs' 3780-d "
                             "(2x2-cell blocks, L2-Hys)")
    parser.add_argument("--data", type=Path, default=None, metavar="NPZ",
                        help="pedestrian windows in the course's npz layout (train_pos, train_neg, eval_pos, ...); "
                             "default: the rendered set data/generated/pedestrian_dataset.npz")
    parser.add_argument("--test-data", type=Path, default=None, metavar="NPZ",
                        help="test on this npz's test split instead of --data's (e.g. real windows)")
    parser.add_argument("--logdir", type=Path, default=None, metavar="DIR",
                        help="TensorBoard logs and checkpoints "
                             "(default: data/generated/training_checkpoints/<type>/)")
    parser.add_argument("--lr", type=float, default=None, help="learning rate (default: 0.1 toy, 0.05 hog)")
    parser.add_argument("--lam", type=float, default=None,
                        help="lambda of lambda ||W||^2 (default: 1e-4 toy, 1e-3 hog)")
    parser.add_argument("--steps", type=int, default=10000, help="minibatch steps (batch 32)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the toy data, the initial W and the batches")
    parser.add_argument("--plot", type=Path, default=None, metavar="OUT.png",
                        help="toy: where to save the decision-boundary plot "
                             "(default: data/generated/plots/svm_toy_<feature>.png)")


def load_windows(path: Path, role: str) -> dict:
    """The six arrays of a pedestrian npz, checked by the dataset's loader; a CommandError names what is wrong."""
    from hw2lib.cli import CommandError
    from hw2lib.pedestrians.data import DatasetError, load_npz

    try:
        return load_npz(path)
    except DatasetError as err:
        raise CommandError(f"{role} {err}") from None


MAX_STEPS = 200_000  # the batch indices are built up front: 200 000 x 32 of them is 51 MB
MAX_LR = MAX_LAM = 100.0


def check_args(args) -> None:
    """Every argument checked before anything is read or written (one line naming the flag)."""
    from hw2lib import safe_io
    from hw2lib.cli import CommandError, check_count, check_number, check_seed

    check_count(args.steps, "--steps", MAX_STEPS)
    check_seed(args.seed)
    if args.lr is not None:
        check_number(args.lr, "--lr", 0.0, MAX_LR)
    if args.lam is not None:
        check_number(args.lam, "--lam", 0.0, MAX_LAM, low_inclusive=True)
    from hw2lib.pedestrians.svm import DEFAULTS

    lr = DEFAULTS[args.type].lr if args.lr is None else args.lr
    lam = DEFAULTS[args.type].lam if args.lam is None else args.lam
    if lr * lam >= 1:  # W <- (1 - 2 lr lam) W - lr (hinge gradient): |1 - 2 lr lam| >= 1 diverges
        raise CommandError(f"--lr {lr:g} --lam {lam:g}: lr * lam must be < 1, else the weight decay of each "
                           "step overshoots and W diverges")
    if args.logdir is not None:
        safe_io.check_output_path(args.logdir, "--logdir", folder=True, make_parents=True)
    if args.plot is not None:
        if args.type != "toy":
            raise CommandError("--plot is for --type toy (the decision-boundary plot)")
        safe_io.check_output_path(args.plot, "--plot", safe_io.FIGURE_SUFFIXES)


def run(args) -> dict:
    from hw2lib import safe_io
    from hw2lib.cli import CommandError
    from hw2lib.pedestrians import svm

    check_args(args)
    try:
        if args.logdir is not None:
            return _run(args)
        # the default log folder starts afresh, as the original did, but is only replaced when training
        # succeeded: it is trained into a temporary folder swapped in at the end
        final = svm.CHECKPOINTS_DIR / args.type
        with safe_io.atomic_dir(final) as tmp:
            args.logdir = tmp
            result = _run(args)
        return {k: v.replace(str(tmp), str(final)) if isinstance(v, str) else v for k, v in result.items()}
    except NotImplementedError as err:
        raise CommandError(f"student part not written yet: {err}") from None


def _data(args):
    """(data splits, feature function, test source, seconds spent on HOG) of the run."""
    import time

    from hw2lib.cli import CommandError
    from hw2lib.paths import GENERATED_DIR
    from hw2lib.pedestrians import svm

    if args.type == "toy":
        if args.data or args.test_data:
            raise CommandError("--data and --test-data are for --type hog; the toy data is generated")
        return svm.toy_data(args.seed), svm.FEATURES[args.feature], "toy", 0.0
    path = args.data or GENERATED_DIR / "pedestrian_dataset.npz"
    if args.data is None and not path.exists():
        raise CommandError(f"no rendered pedestrian set at {path}: run `hw2 data pedestrians` first "
                           "(or pass --data NPZ)")
    t0 = time.perf_counter()
    data = svm.get_hog_data(load_windows(path, "--data"), args.hog, progress=True)
    test_source = str(path)
    if args.test_data:
        test = svm.get_hog_data(load_windows(args.test_data, "--test-data"), args.hog, progress=True)
        data["x_test"], data["y_test"] = test["x_test"], test["y_test"]
        test_source = str(args.test_data)
    return data, svm.identity_features, test_source, time.perf_counter() - t0


def _run(args) -> dict:
    import shutil

    import numpy as np
    import torch

    from hw2lib.paths import GENERATED_DIR
    from hw2lib.pedestrians import svm

    torch.set_num_threads(1)  # minibatch SGD with batch 32 is fastest on one thread
    default_logdir = svm.CHECKPOINTS_DIR / args.type
    logdir = args.logdir or default_logdir
    data, feature, test_source, hog_seconds = _data(args)
    base = svm.DEFAULTS[args.type]
    params = svm.SVMParams(lr=base.lr if args.lr is None else args.lr, lam=base.lam if args.lam is None else args.lam,
                           steps=args.steps, seed=args.seed)
    if logdir == default_logdir:
        shutil.rmtree(logdir, ignore_errors=True)  # as the original: training starts afresh
    logdir.mkdir(parents=True, exist_ok=True)
    x = {s: feature(data[f"x_{s}"]) for s in svm.SPLITS}
    trained = svm.train(x["train"], data["y_train"], params, x["eval"], data["y_eval"], logdir=logdir,
                        checkpoint_dir=logdir, progress=True)
    pred = trained.predict(x["test"])
    y_test = data["y_test"][:, 0]
    result = {"type": args.type, "feature": args.feature if args.type == "toy" else f"hog:{args.hog}",
              "train_accuracy": trained.evaluate(x["train"], data["y_train"]),
              "eval_accuracy": trained.evaluate(x["eval"], data["y_eval"]),
              "test_accuracy": float(np.mean(pred == y_test)),
              "test_balanced_accuracy": svm.balanced_accuracy(y_test, pred),
              "test_data": test_source, "lambda": params.lam, "lr": params.lr, "steps": params.steps,
              "seconds": round(trained.seconds, 3), "margin": trained.margin,
              "misclassified": np.flatnonzero(pred != y_test).tolist(), "logdir": str(logdir)}
    if args.type == "toy":
        from hw2lib.pedestrians.plots import plot_toy

        out = args.plot or GENERATED_DIR / "plots" / f"svm_toy_{args.feature}.png"
        out.parent.mkdir(parents=True, exist_ok=True)
        plot_toy(data, trained, feature, args.feature, out=out)
        result["plot"] = str(out)
    else:
        out = logdir / "hog_misclass_idx.npy"
        np.save(out, np.asarray(result["misclassified"], dtype=np.int64))
        result["misclassified_file"] = str(out)
        result["hog_seconds"] = round(hog_seconds, 3)
        result["test_size"] = int(len(y_test))
    return result


def describe(result) -> str:
    lines = [f"SVM on {result['type']} data with {result['feature']} features (lambda {result['lambda']:g}, "
             f"lr {result['lr']:g}, {result['steps']} steps in {result['seconds']:.2f} s)",
             f"accuracy: train {result['train_accuracy']:.2%}, eval {result['eval_accuracy']:.2%}, "
             f"test {result['test_accuracy']:.2%} (balanced {result['test_balanced_accuracy']:.2%}) on "
             f"{result['test_data']}",
             f"margin 2/||W|| = {result['margin']:.4g}; {len(result['misclassified'])} test points misclassified",
             f"TensorBoard: tensorboard --logdir {result['logdir']}"]
    if "plot" in result:
        lines.append(f"decision boundary plot: {result['plot']}")
    if "misclassified_file" in result:
        lines.append(f"misclassified test indices (positives first): {result['misclassified_file']}")
    return "\n".join(lines)
