"""Problem 2's checks, one set for the notebook's check cells and `hw2 grade P2`.

The ground truth is geometry, never a copy of the solution: points placed about known lines
(FitLine), a corner of known position (FindSplit), walls of known position sampled with noise well
below the threshold (SplitLinesRecursive, MergeColinearNeighbors), and the committed scans of the
course room judged against its exact boundary by `hw2lib.lines.quality` (the parameter choice).

Under `hw2 grade` each of the four functions runs in the grader's worker one call at a time
(SplitLinesRecursive's recursion stays there); part (ii)'s notebook cell runs in the worker, which
returns `tuned`, and the pipeline then runs here with those parameters, calling the four functions
in the worker.
"""

import numpy as np

from hw2lib.angles import wrap_angle
from hw2lib.handout import CheckFailed, check
from hw2lib.lines import split_merge as sm
from hw2lib.lines.params import HANDOUT_PARAMS, LineParams, LineParamsError, line_params

TOL_FIT = 1e-6          # FitLine on points placed exactly symmetric about a line: rad and m
NOISE = 0.003           # m: noise of the synthetic walls, well below LINE_POINT_DIST_THRESHOLD 0.02
TOL_WALL = 0.02         # rad and m: a fitted line on a noisy synthetic wall


def _polar(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.arctan2(p[:, 1], p[:, 0]), np.hypot(p[:, 0], p[:, 1])


def _about_line(alpha: float, r: float, s: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Points r n + s t + e n of the line x cos(alpha) + y sin(alpha) = r (n its normal, t along it)."""
    n, t = np.array([np.cos(alpha), np.sin(alpha)]), np.array([-np.sin(alpha), np.cos(alpha)])
    return r * n + s[:, None] * t + e[:, None] * n


def _known_lines(rng, count: int = 24):
    """(alpha, r, theta, rho): points in pairs at s with perpendicular offsets +e and -e. The offsets
    sum to zero and are uncorrelated with s, so the least-squares line is (alpha, r) exactly."""
    alphas = np.concatenate([[0.0, np.pi / 2, -np.pi / 2, np.pi - 1e-3, -np.pi + 1e-3],
                             rng.uniform(-np.pi, np.pi, count - 5)])
    out = []
    for alpha in alphas:
        r = rng.uniform(0.3, 6.0)
        s = rng.uniform(-2, 2, rng.integers(3, 30)) + rng.uniform(-3, 3)
        e = rng.uniform(0, 0.05, len(s))
        theta, rho = _polar(_about_line(alpha, r, np.concatenate([s, s]), np.concatenate([e, -e])))
        order = rng.permutation(len(theta))
        out.append((alpha, r, theta[order], rho[order]))
    return out


def _fit(theta, rho):
    got = sm.FitLine(theta, rho)
    try:
        alpha, r = (float(v) for v in got)
    except (TypeError, ValueError):
        raise CheckFailed(f"FitLine should return (alpha, r), two numbers; got {type(got).__name__}") from None
    return alpha, r


@check("P2 (i) FitLine", timeout=30)
def check_fitline() -> str:
    cases = _known_lines(np.random.default_rng(0))
    errors = []
    for alpha, r, theta, rho in cases:
        a, d = _fit(theta, rho)
        if not (d >= 0 and -np.pi < a <= np.pi):
            raise CheckFailed(f"FitLine gave alpha = {a:.4f}, r = {d:.4f}: the handout's form has r >= 0 and "
                              "alpha in (-pi, pi]")
        errors.append((abs(float(wrap_angle(a - alpha))), abs(d - r)))
    errors = np.array(errors)
    bad = np.flatnonzero(errors.max(axis=1) > TOL_FIT)
    if len(bad):
        raise CheckFailed(f"on {len(cases)} point sets placed symmetrically about known lines, {len(bad)} fits are "
                          f"off (worst {errors[:, 0].max():.2g} rad, {errors[:, 1].max():.2g} m; tolerance "
                          f"{TOL_FIT:g}): eq. (3) minimises the perpendicular distances to the line")
    return f"eq. (3) recovers {len(cases)} known lines to {TOL_FIT:g} rad / m, with r >= 0 and alpha in (-pi, pi]"


def _chord(p0, p1) -> tuple[float, float]:
    """(alpha, r) of the line through two points (geometry, not a fit)."""
    d = p1 - p0
    n = np.array([d[1], -d[0]]) / np.hypot(*d)
    r = float(n @ p0)
    if r < 0:
        n, r = -n, -r
    return float(np.arctan2(n[1], n[0])), r


def _corner(n_a: int = 10, n_b: int = 9):
    """An L: wall x = 2 up to the corner (2, 1) (included, index n_a - 1), then wall y = 1 leftwards."""
    leg_a = np.stack([np.full(n_a, 2.0), np.linspace(-1.0, 1.0, n_a)], axis=1)
    leg_b = np.stack([np.linspace(1.9, 1.0, n_b), np.full(n_b, 1.0)], axis=1)
    p = np.vstack([leg_a, leg_b])
    return p, n_a - 1


def _split(theta, rho, alpha, r, params) -> int:
    k = sm.FindSplit(theta, rho, alpha, r, params)
    if not isinstance(k, int | np.integer):
        raise CheckFailed(f"FindSplit should return an int index (-1 for no split); got {type(k).__name__}")
    return int(k)


@check("P2 (i) FindSplit", timeout=30)
def check_findsplit() -> str:
    params = line_params()
    p, corner = _corner()
    theta, rho = _polar(p)
    alpha, r = _chord(p[0], p[-1])
    k = _split(theta, rho, alpha, r, params)
    if k != corner:
        raise CheckFailed(f"on an L of {len(p)} points against the chord through its ends, the split should be at "
                          f"the corner, the farthest point (index {corner}); got {k}")
    convex = p[0] + p[-1] - p   # the L turned about its chord's middle: the corner on the robot's side
    k = _split(*_polar(convex), *_chord(convex[0], convex[-1]), params)
    if k != corner:
        raise CheckFailed(f"on an L whose corner lies between the chord and the robot (its distance to the chord's "
                          f"line negative in x cos(alpha) + y sin(alpha) - r), the split should be at the corner "
                          f"(index {corner}); got {k} (a point's distance to the line is the absolute value)")
    if _split(theta, rho, alpha, r, line_params({"LINE_POINT_DIST_THRESHOLD": 5.0})) != -1:
        raise CheckFailed("with LINE_POINT_DIST_THRESHOLD = 5 m no point of the L is too far: expected -1 "
                          "(use params['LINE_POINT_DIST_THRESHOLD'])")
    rng = np.random.default_rng(1)
    s = np.linspace(-1, 1, 30)
    wall = _about_line(0.4, 2.0, s, rng.uniform(-0.015, 0.015, len(s)))
    if _split(*_polar(wall), 0.4, 2.0, params) != -1:
        raise CheckFailed("a wall whose points all lie within 1.5 cm of the given line (threshold 2 cm) should not "
                          "split: expected -1")
    return "splits an L at its corner, not a wall within the threshold, and follows the threshold parameter"


def _walls(rng):
    """A U of three walls around the robot (right x = 1.5, front y = 1.5, left x = -1.5), in scan order,
    with NOISE perpendicular noise; returns points, the noise-free points and each point's wall."""
    step = 0.05
    right = np.stack([np.full(40, 1.5), -0.5 + step * np.arange(40) + step / 2], axis=1)
    front = np.stack([1.5 - step * np.arange(60) - step / 2, np.full(60, 1.5)], axis=1)
    left = np.stack([np.full(40, -1.5), 1.5 - step * np.arange(40) - step / 2], axis=1)
    truth = np.vstack([right, front, left])
    normal = np.vstack([np.tile([1.0, 0], (40, 1)), np.tile([0, 1.0], (60, 1)), np.tile([1.0, 0], (40, 1))])
    noisy = truth + rng.normal(0, NOISE, len(truth))[:, None] * normal
    return noisy, truth, np.repeat([0, 1, 2], [40, 60, 40])


WALLS = [(0.0, 1.5), (np.pi / 2, 1.5), (np.pi, 1.5)]   # (alpha, r) of right, front and left


def _as_lines(result, name):
    try:
        alpha, r, idx = result
        alpha, r, idx = np.asarray(alpha, float).ravel(), np.asarray(r, float).ravel(), np.asarray(idx, int)
    except (TypeError, ValueError):
        raise CheckFailed(f"{name} should return alpha (L,), r (L,) and pointIdx (L, 2)") from None
    if idx.ndim != 2 or idx.shape[1] != 2 or not len(alpha) == len(r) == len(idx):
        raise CheckFailed(f"{name} should return alpha (L,), r (L,) and pointIdx (L, 2); got shapes "
                          f"{alpha.shape}, {r.shape}, {idx.shape}")
    return alpha, r, idx


def _matches(alpha, r, wall) -> bool:
    return abs(float(wrap_angle(alpha - wall[0]))) <= TOL_WALL and abs(r - wall[1]) <= TOL_WALL


def _tiles(idx, start, end) -> bool:
    return len(idx) > 0 and idx[0, 0] == start and idx[-1, 1] == end and np.all(idx[1:, 0] == idx[:-1, 1]) \
        and np.all(idx[:, 1] > idx[:, 0])


@check("P2 (i) SplitLinesRecursive", timeout=60)
def check_split_lines() -> str:
    params = line_params()
    noisy, truth, wall_of = _walls(np.random.default_rng(2))
    theta, rho = _polar(noisy)
    start, end = 3, len(theta) - 2
    alpha, r, idx = _as_lines(sm.SplitLinesRecursive(theta, rho, start, end, params), "SplitLinesRecursive")
    if not _tiles(idx, start, end):
        raise CheckFailed(f"SplitLinesRecursive(theta, rho, {start}, {end}) should return pieces [start, end) that "
                          f"tile [{start}, {end}) in order (indices into the whole scan); got {idx.tolist()[:6]}")
    reach = params["LINE_POINT_DIST_THRESHOLD"] + 4 * NOISE
    for k, (i, j) in enumerate(idx):
        inner = wall_of[i + 1:j - 1] if j - i > 2 else wall_of[i:j]
        if len(set(inner.tolist())) > 1:
            raise CheckFailed(f"on a U of three walls with {NOISE * 1000:.0f} mm noise, piece [{i}, {j}) spans two "
                              "walls: split where the farthest point exceeds the threshold, recurse on both pieces")
        far = np.abs(truth[i:j][wall_of[i:j] == inner[0]] @ [np.cos(alpha[k]), np.sin(alpha[k])] - r[k]).max()
        if far > reach:
            raise CheckFailed(f"piece [{i}, {j}) of a U of three walls: its line (alpha, r) passes {far:.3f} m from "
                              f"its wall; expected within {reach:.3f} m (the line fitted to the piece's points)")
    single = _walls(np.random.default_rng(3))[0][40:100]
    a1, r1, idx1 = _as_lines(sm.SplitLinesRecursive(*_polar(single), 0, 60, params), "SplitLinesRecursive")
    if len(idx1) != 1 or not _matches(a1[0], r1[0], WALLS[1]):
        raise CheckFailed(f"one straight wall within the threshold should stay one line; got {len(idx1)} pieces")
    return (f"splits a U of three noisy walls into {len(idx)} pieces, each on one true wall and fitted to it, keeps "
            "a straight wall whole, indices into the whole scan")


@check("P2 (i) MergeColinearNeighbors", timeout=30)
def check_merge() -> str:
    params = line_params()
    noisy, _, _ = _walls(np.random.default_rng(4))
    theta, rho = _polar(noisy)
    front = [(40, 52), (52, 70), (70, 85), (85, 100)]
    pieces = [(40 - 20, 40)] + front          # the end of the right wall, then the front wall in four
    walls = [WALLS[0]] + [WALLS[1]] * 4
    off = np.array([0.0, 0.04, -0.03, 0.05, -0.04])   # the pieces' own lines, off their wall (short, noisy fits)
    alpha = np.array([w[0] for w in walls]) + off
    r = np.array([w[1] for w in walls]) - off
    got = _as_lines(sm.MergeColinearNeighbors(theta, rho, alpha, r, np.array(pieces), params),
                    "MergeColinearNeighbors")
    a, d, idx = got
    if idx.tolist() != [[20, 40], [40, 100]]:
        raise CheckFailed(f"five neighbouring pieces, one on a wall and four on the perpendicular wall, should merge "
                          f"into [[20, 40], [40, 100]]; got {idx.tolist()}")
    if not (_matches(a[0], d[0], WALLS[0]) and _matches(a[1], d[1], WALLS[1])):
        raise CheckFailed("the merged lines should be the union's fits (the two true walls, (alpha, r) = (0, 1.5) and "
                          f"(pi/2, 1.5), within {TOL_WALL} rad / m; the four pieces were given lines 0.03-0.05 off "
                          f"the wall); got alpha {np.round(a, 3).tolist()}, r {np.round(d, 3).tolist()}")
    return "merges four colinear pieces of a wall into one and keeps the perpendicular wall apart"


# Coverage counts every face the returns hit, also one that two or three beams see: the 4-degree scan
# sees many such faces (the handout's algorithm covers about 81% of its boundary at best, the others 93-95%).
MIN_COVERAGE = {360: 0.90, 180: 0.90, 90: 0.75}
CRITERIA = ("every segment within 5 cm of a true boundary, no segment bridging two objects, >= 90% of the hit "
            "boundary covered (>= 75% on the sparse 90-beam scan)")


# The knobs of the original handout; part (ii) tunes these, starting from HANDOUT_PARAMS.
HANDOUT_KNOBS = ("LINE_POINT_DIST_THRESHOLD", "MIN_POINTS_PER_SEGMENT", "MIN_SEG_LENGTH", "MAX_P2P_DIST")


def _handout_tuned(name: str, params) -> LineParams:
    """A student's parameter dict on the handout's algorithm: keys other than HANDOUT_KNOBS must keep
    their HANDOUT_PARAMS values (no gap test, no adaptive threshold), missing keys come from it."""
    try:
        params = dict(params)
    except (TypeError, ValueError):
        raise CheckFailed(f"{name}: each entry of `tuned` should be a parameter dict") from None
    changed = sorted(k for k, v in params.items() if k not in HANDOUT_KNOBS and k in HANDOUT_PARAMS
                     and v != HANDOUT_PARAMS[k])
    if changed:
        raise CheckFailed(f"{name}: part (ii) tunes the handout's algorithm: start from HANDOUT_PARAMS and change "
                          f"only {', '.join(HANDOUT_KNOBS)}; these differ from HANDOUT_PARAMS: {', '.join(changed)}")
    try:
        return line_params({**HANDOUT_PARAMS, **params})
    except LineParamsError as err:
        raise CheckFailed(f"{name}: {err}") from None


@check("P2 (ii) parameters", timeout=60)
def check_parameters(tuned=None) -> str:
    """The parameters chosen per scan (the notebook's `tuned`, one dict per committed scan) meet the
    three quality criteria on every scan with the handout's algorithm: only HANDOUT_KNOBS may differ
    from HANDOUT_PARAMS (the gap test and the adaptive threshold of the library's default stay off)."""
    from hw2lib.lines.pipeline import extract_scan_lines
    from hw2lib.lines.quality import assess_lines
    from hw2lib.lines.scans import course_scan_paths, read_scan_csv

    if tuned is None:
        from hw2lib.handout import notebook

        # the graded tree's cell, run where the student's code runs (the grader's worker)
        cell = notebook.part_cell_values("notebooks/P2_line_extraction.ipynb", "P2 (ii) parameters", ["tuned"])
        if "tuned" not in cell:
            raise CheckFailed("the parameter cell should set `tuned`, a list of one parameter dict per scan")
        tuned = cell["tuned"]
    paths = course_scan_paths()
    if len(tuned) != len(paths):
        raise CheckFailed(f"`tuned` should hold {len(paths)} parameter dicts, one per scan in the order "
                          f"{[p.name for p in paths]}; got {len(tuned)}")
    for path, params in zip(paths, tuned, strict=True):
        params = _handout_tuned(path.name, params)
        scan = read_scan_csv(path)
        lines = extract_scan_lines(scan, params)
        q = assess_lines(lines.segend, lines.x_r, lines.y_r, lines.theta)
        if q.on_boundary < 1.0 or q.n_bridging or q.coverage < MIN_COVERAGE[len(scan)]:
            raise CheckFailed(f"with your parameters for {path.name}: {q.n_segments} segments, "
                              f"{q.on_boundary:.0%} on a true boundary, {q.n_bridging} bridging, {q.coverage:.1%} "
                              f"of the boundary covered; expected {CRITERIA}")
    return f"on all {len(paths)} scans, the handout's algorithm with your {', '.join(HANDOUT_KNOBS)}: {CRITERIA}"


### BEGIN HIDDEN TESTS
@check("P2 (i) FitLine", hidden=True)
def hidden_fitline_two_points() -> str:
    """Two points: the least-squares line is the line through them (its chord)."""
    p = np.array([[3.0, -1.0], [2.0, 4.0]])
    alpha, r = _fit(*_polar(p))
    a_true, r_true = _chord(p[0], p[1])
    if abs(float(wrap_angle(alpha - a_true))) > 1e-9 or abs(r - r_true) > 1e-9:
        raise CheckFailed("two points: the fitted line should pass through both (hidden test)")
    return "two points give the line through them (hidden)"
### END HIDDEN TESTS
