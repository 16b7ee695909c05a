"""Input checks shared by the handout's functions: errors a student understands.

The functions a student calls directly (estimateHomography, FitLine, ExtractLines,
writeCalibrationYaml, ...) call these at their top, outside the SOLUTION regions, so the student
version keeps them. Each raises `InputError` (a ValueError) with one line that names the function,
the argument and what is wrong:

    validate.arrays("estimateHomography", u_meas=u, v_meas=v, X=X, Y=Y, min_count=4)
    validate.not_collinear("estimateHomography", X, Y)
    validate.array("writeCalibrationYaml", "A", A, shape=(3, 3))
    validate.seed("write_dataset", seed)
"""

import math

import numpy as np


class InputError(ValueError):
    """Bad input from a user or a student: one line saying what is wrong (the CLI: exit status 2)."""


def _as_float(func: str, name: str, value) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{func}: {name} must be numbers, got {type(value).__name__}") from None


def _first_bad(a: np.ndarray) -> str:
    idx = np.argwhere(~np.isfinite(a))[0]
    where = ", ".join(str(int(i)) for i in idx)
    return f"{a[tuple(idx)]} at index {where}"


def array(func: str, name: str, value, shape=None, finite: bool = True) -> np.ndarray:
    """`value` as a float array; InputError unless it has `shape` (None: any; -1: any length on that
    axis) and, with `finite`, no NaN or inf."""
    # (a float array as it is: these checks run on every call of the handout's functions, inner ones too)
    a = value if type(value) is np.ndarray and value.dtype == np.float64 else _as_float(func, name, value)
    if shape is not None:
        ok = a.ndim == 1 if shape == (-1,) else \
            a.ndim == len(shape) and all(s in (-1, n) for s, n in zip(shape, a.shape, strict=False))
        if not ok:
            want = " x ".join("N" if s == -1 else str(s) for s in shape)
            raise InputError(f"{func}: {name} must have shape ({want}), got {a.shape}")
    # (one sum first: it is finite exactly when every element is, but for an overflow, checked below)
    if finite and a.size and not math.isfinite(a.sum()) and not np.isfinite(a).all():
        raise InputError(f"{func}: {name} must be finite numbers, got {_first_bad(a)}")
    return a


def arrays(func: str, min_count: int = 0, finite: bool = True, **named) -> list[np.ndarray]:
    """1-D float arrays of one length >= `min_count` (each finite with `finite`), in the order given."""
    out = [array(func, name, value, shape=(-1,), finite=finite) for name, value in named.items()]
    n = len(out[0]) if out else 0
    if any(len(a) != n for a in out):
        raise InputError(f"{func}: {', '.join(named)} must have one length, got "
                         + ", ".join(f"{k} {len(a)}" for k, a in zip(named, out, strict=True)))
    if n < min_count:
        raise InputError(f"{func}: needs at least {min_count} point{'s' if min_count != 1 else ''}, got {n}")
    return out


def numbers(func: str, **named) -> list[float]:
    """Finite numbers (scalars), in the order given."""
    out = []
    for name, value in named.items():
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise InputError(f"{func}: {name} must be a number, got {value!r}") from None
        if not math.isfinite(v):
            raise InputError(f"{func}: {name} must be a finite number, got {v}")
        out.append(v)
    return out


def not_collinear(func: str, X, Y, rel_tol: float = 1e-9) -> None:
    """InputError when the points (X_i, Y_i) all lie on one line (a homography needs a plane)."""
    P = np.stack([np.asarray(X, float), np.asarray(Y, float)], axis=1)
    P = P - P.mean(axis=0)
    s = np.linalg.svd(P, compute_uv=False)
    if s.size < 2 or s[1] <= rel_tol * max(s[0], 1e-300):
        raise InputError(f"{func}: the points lie on one line; a homography needs at least 4 points "
                         "spread over the plane")


def seed(func: str, value) -> int:
    """A seed for numpy's generators: an integer >= 0."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{func}: seed must be an integer >= 0, got {value!r}")
    if value < 0:
        raise InputError(f"{func}: seed must be an integer >= 0, got {value}")
    return int(value)


def positive(func: str, name: str, value, upper: float | None = None) -> float:
    """A finite number > 0 (and <= `upper` when given)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{func}: {name} must be a number, got {value!r}") from None
    if not (np.isfinite(v) and v > 0) or (upper is not None and v > upper):
        bound = f" and at most {upper:g}" if upper is not None else ""
        raise InputError(f"{func}: {name} must be a finite number > 0{bound}, got {value!r}")
    return v
