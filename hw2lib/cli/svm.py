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
    parser.add_argument("--hog-engine", choices=["plain", "table"], default="plain",
                        help="plain: the cell histograms of hw2lib/pedestrians/hog.py (part (v)); table: the same "
                             "numbers by the lookup-table engine of hw2lib/pedestrians/hog_engine.py (faster)")
    parser.add_argument("--gradient", choices=["autograd", "hand-written"], default="autograd",
                        help="autograd: train on the gradient of svm_loss (part (iii)); hand-written: the "
                             "textbook subgradient written out (faster, blind to svm_loss)")
    parser.add_argument("--data", type=Path, default=None, metavar="NPZ",
                        help="pedestrian windows in the course's npz layout (train_pos, train_neg, eval_pos, ...); "
                             "lambda and the threshold are chosen on its eval split. Default: the rendered set "
                             "data/generated/pedestrian_dataset.npz, with lambda and the threshold chosen on the "
                             "eval split of another render seed (pedestrian_dataset_selection.npz beside it)")
    parser.add_argument("--test-data", type=Path, default=None, metavar="NPZ",
                        help="test on this npz's windows instead of --data's test split (e.g. real windows): all "
                             "three of its splits (the model has seen none of them), or --test-split test")
    parser.add_argument("--test-split", choices=["all", "test"], default=None,
                        help="which windows of --test-data to test on (default: all)")
    parser.add_argument("--logdir", type=Path, default=None, metavar="DIR",
                        help="TensorBoard logs and checkpoints "
                             "(default: data/generated/training_checkpoints/<type>/)")
    parser.add_argument("--lr", type=float, default=None, help="learning rate (default: 0.1 toy, 0.05 hog)")
    parser.add_argument("--lam", type=float, default=None,
                        help="lambda of lambda ||W||^2 (default: 1e-4 toy; hog: the best of "
                             "1e-4, 3e-4, 1e-3, 3e-3, 1e-2 on the selection split)")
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
    if args.type == "toy" and (args.data or args.test_data or args.test_split):
        raise CommandError("--data, --test-data and --test-split are for --type hog; the toy data is generated")
    if args.test_split and not args.test_data:
        raise CommandError("--test-split chooses windows of --test-data NPZ; give --test-data too")
    if args.plot is not None:
        if args.type != "toy":
            raise CommandError("--plot is for --type toy (the decision-boundary plot)")
        safe_io.check_output_path(args.plot, "--plot", safe_io.FIGURE_SUFFIXES)


def run(args) -> dict:
    from hw2lib import safe_io
    from hw2lib.cli import CommandError
    from hw2lib.pedestrians import svm
    from hw2lib.pedestrians.svm import LossNotDifferentiable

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
    except LossNotDifferentiable as err:
        raise CommandError(str(err)) from None


def _windows(args) -> tuple[dict, str, str]:
    """(the six arrays to train, select and test on, where the selection split is from, test source).

    The eval split is the selection split: --data's own, or for the rendered set the eval split of the
    second render seed beside it. --test-data replaces the test split (all of its windows by default).
    """
    import numpy as np

    from hw2lib.cli import CommandError
    from hw2lib.paths import GENERATED_DIR
    from hw2lib.pedestrians.data import SPLITS, DatasetError, load_selection

    path = args.data or GENERATED_DIR / "pedestrian_dataset.npz"
    if args.data is None and not path.exists():
        raise CommandError(f"no rendered pedestrian set at {path}: run `hw2 data pedestrians` first "
                           "(or pass --data NPZ)")
    windows, select_source = load_windows(path, "--data"), f"{path} (eval split)"
    if args.data is None:
        try:
            selection = load_selection(path)
        except DatasetError as err:
            raise CommandError(str(err)) from None
        windows["eval_pos"], windows["eval_neg"] = selection["pos"], selection["neg"]
        select_source = f"{path.with_name(path.stem + '_selection.npz')} (eval split of render seed +1)"
    test_source = f"{path} (test split)"
    if args.test_data:
        split = args.test_split or "all"
        if split == "all" and args.test_data.resolve() == path.resolve():
            raise CommandError(f"--test-data {args.test_data} is the training set: all its windows include the "
                               "training windows (use --test-split test)")
        test = load_windows(args.test_data, "--test-data")
        splits = SPLITS if split == "all" else ("test",)
        for kind in ("pos", "neg"):
            windows[f"test_{kind}"] = np.concatenate([test[f"{s}_{kind}"] for s in splits])
        test_source = f"{args.test_data} ({'all three splits' if split == 'all' else 'test split'})"
    return windows, select_source, test_source


def _data(args):
    """(data splits, feature function, selection source, test source, seconds spent on HOG) of the run."""
    import time

    from hw2lib.pedestrians import svm

    if args.type == "toy":
        return svm.toy_data(args.seed), svm.FEATURES[args.feature], "toy (eval split)", "toy", 0.0
    from hw2lib.pedestrians.hog_engine import ENGINES

    windows, select_source, test_source = _windows(args)
    t0 = time.perf_counter()
    data = svm.get_hog_data(windows, args.hog, progress=True, histograms=ENGINES[args.hog_engine])
    return data, svm.identity_features, select_source, test_source, time.perf_counter() - t0


def _train(args, x, data, logdir):
    """(TrainedSVM, lambda, threshold, selection table): toy with the given lambda and threshold 0; hog with
    lambda (unless --lam) and threshold chosen on the eval (selection) split."""
    from hw2lib.pedestrians import selection, svm

    base = svm.DEFAULTS[args.type]
    params = svm.SVMParams(lr=base.lr if args.lr is None else args.lr, lam=base.lam if args.lam is None else args.lam,
                           steps=args.steps, seed=args.seed)
    options = dict(x_eval=x["eval"], y_eval=data["y_eval"], logdir=logdir, checkpoint_dir=logdir, progress=True)
    if args.type == "toy":
        return svm.train(x["train"], data["y_train"], params, gradient=args.gradient, **options), params.lam, 0.0, []
    lambdas = selection.LAMBDAS if args.lam is None else (args.lam,)
    chosen = selection.select(x["train"], data["y_train"], x["eval"], data["y_eval"], params, lambdas,
                              args.gradient, **options)
    return chosen["trained"], chosen["lambda"], chosen["threshold"], chosen["table"]


def _run(args) -> dict:
    import json
    import shutil
    import time

    import numpy as np
    import torch

    from hw2lib.pedestrians import selection, svm

    torch.set_num_threads(1)  # minibatch SGD with batch 32 is fastest on one thread
    default_logdir = svm.CHECKPOINTS_DIR / args.type
    logdir = args.logdir or default_logdir
    data, feature, select_source, test_source, hog_seconds = _data(args)
    if logdir == default_logdir:
        shutil.rmtree(logdir, ignore_errors=True)  # as the original: training starts afresh
    logdir.mkdir(parents=True, exist_ok=True)
    x = {s: feature(data[f"x_{s}"]) for s in svm.SPLITS}
    t0 = time.perf_counter()
    trained, lam, threshold, table = _train(args, x, data, logdir)
    scores, y_test = trained.scores(x["test"]), data["y_test"][:, 0]
    pred = selection.labels_at(scores, threshold)
    result = {"type": args.type, "feature": args.feature if args.type == "toy" else f"hog:{args.hog}",
              "train_accuracy": trained.evaluate(x["train"], data["y_train"]),
              "eval_accuracy": trained.evaluate(x["eval"], data["y_eval"]),
              "test_accuracy": float(np.mean(pred == y_test)),
              "test_balanced_accuracy": svm.balanced_accuracy(y_test, pred),
              "test_data": test_source, "lambda": lam, "threshold": threshold, "lr": trained.params.lr,
              "steps": trained.params.steps, "gradient": args.gradient,
              "seconds": round(trained.seconds, 3), "margin": trained.margin,
              "misclassified": np.flatnonzero(pred != y_test).tolist(), "logdir": str(logdir)}
    if args.type == "toy":
        result["plot"] = str(_plot_toy(args, data, trained, feature))
    else:
        result.update(_hog_figures(args, trained, scores, y_test, pred, table, select_source, hog_seconds, logdir))
        result["selection_seconds"] = round(time.perf_counter() - t0, 3)
        (logdir / "decision.json").write_text(json.dumps({k: result[k] for k in ("lambda", "threshold",
                                                                                  "selection")}, indent=1))
    return result


def _plot_toy(args, data, trained, feature):
    from hw2lib.paths import GENERATED_DIR
    from hw2lib.pedestrians.plots import plot_toy

    out = args.plot or GENERATED_DIR / "plots" / f"svm_toy_{args.feature}.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    plot_toy(data, trained, feature, args.feature, out=out)
    return out


def _hog_figures(args, trained, scores, y_test, pred, table, select_source, hog_seconds, logdir) -> dict:
    import numpy as np

    from hw2lib.pedestrians import selection

    out = logdir / "hog_misclass_idx.npy"
    np.save(out, np.flatnonzero(pred != y_test).astype(np.int64))
    return {"hog_engine": args.hog_engine, "selection": {"source": select_source, "table": table},
            "test_balanced_accuracy_at_zero": selection.balanced_accuracy_at(scores, y_test, 0.0),
            "test_recall_people": float(np.mean(pred[y_test == 1] == 1)),
            "test_recall_background": float(np.mean(pred[y_test == -1] == -1)),
            "misclassified_file": str(out), "hog_seconds": round(hog_seconds, 3), "test_size": int(len(y_test))}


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
    if "selection" in result:
        lines.insert(1, f"lambda and threshold {result['threshold']:+.3f} chosen on {result['selection']['source']} "
                        f"(balanced accuracy at threshold 0 on the test windows: "
                        f"{result['test_balanced_accuracy_at_zero']:.2%})")
    if "misclassified_file" in result:
        lines.append(f"misclassified test indices (positives first): {result['misclassified_file']}")
    return "\n".join(lines)
