"""Repository hygiene: notebooks without outputs, ruff clean, committed data small; the layout's rules
(short functions, imports run downward, student parts well marked)."""

import ast
import json
import re
import subprocess
import sys

import pytest

from hw2lib.paths import REPO_ROOT

NOTEBOOKS = sorted((REPO_ROOT / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_committed_without_outputs(path):
    nb = json.loads(path.read_text())
    dirty = [i for i, cell in enumerate(nb["cells"]) if cell["cell_type"] == "code"
             and (cell.get("outputs") or cell.get("execution_count") is not None)]
    assert not dirty, f"{path.name}: cells {dirty} have outputs or execution counts; strip them"


def _sections(path):
    """(title, code sources) of each '## ' section of a notebook."""
    sections = []
    for cell in json.loads(path.read_text())["cells"]:
        source = "".join(cell["source"])
        if cell["cell_type"] == "markdown":
            sections += [(line[3:].strip(), []) for line in source.splitlines() if line.startswith("## ")]
        elif sections:
            sections[-1][1].append(source)
    return sections


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_every_part_of_a_notebook_ends_with_a_check(path):
    sections = [(title, code) for title, code in _sections(path) if code and title != "Key figures"]
    assert sections, f"{path.name} has no '## ' sections with code"
    unchecked = [title for title, code in sections if not any("assert" in src or "verify(" in src for src in code)]
    assert not unchecked, f"{path.name}: sections without a check cell: {unchecked}"


def test_ruff_clean():
    result = subprocess.run([sys.executable, "-m", "ruff", "check", str(REPO_ROOT)],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_committed_data_is_small():
    files = subprocess.run(["git", "ls-files", "data", "hw2lib/data"], cwd=REPO_ROOT, capture_output=True,
                           text=True).stdout.split()
    total = sum((REPO_ROOT / f).stat().st_size for f in files if (REPO_ROOT / f).exists())
    assert total < 8 * 2**20, f"committed data is {total / 2**20:.1f} MB; keep it to a few MB"
    assert not [f for f in files if f.startswith("data/generated/")]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_draws_inline(path):
    # Without it a kernel started with MPLBACKEND=Agg (CI, make run) shows no figure at all.
    first_code = next(c for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code")
    assert "%matplotlib inline" in "".join(first_code["source"]), f"{path.name}: start with %matplotlib inline"


# ------------------------------------------------------------------------------------------------
# Layout rules: short functions, imports run downward, student parts well marked
# ------------------------------------------------------------------------------------------------

HW2LIB = REPO_ROOT / "hw2lib"
PYTHON_FILES = sorted(p for d in ("hw2lib", "tests", "benchmarks") for p in (REPO_ROOT / d).rglob("*.py"))
# The problem packages: none may import another (P5's detector reaches P4 through robot/).
PROBLEM_PACKAGES = {"calibration", "lines", "pedestrians", "transfer"}
PLOTTING = {"matplotlib", "hw2lib.viz"}


def _module_name(path) -> str:
    return ".".join(path.relative_to(REPO_ROOT).with_suffix("").parts).removesuffix(".__init__")


def _imports(path) -> set[str]:
    """Every module a file imports, at the top or inside functions (`from a import b` counts a and a.b)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names |= {f"{node.module}.{alias.name}" for alias in node.names}
    return names


def _hw2lib_modules():
    return [(path, _module_name(path)) for path in sorted(HW2LIB.rglob("*.py"))]


def test_no_function_is_longer_than_60_lines():
    long = [f"{p.relative_to(REPO_ROOT)}:{node.lineno} {node.name} ({node.end_lineno - node.lineno + 1} lines)"
            for p in PYTHON_FILES for node in ast.walk(ast.parse(p.read_text()))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno + 1 > 60]
    assert not long, "functions over 60 lines: " + "; ".join(long)


def test_no_problem_package_imports_a_sibling():
    bad = []
    for path, module in _hw2lib_modules():
        parts = module.split(".")
        if len(parts) > 2 and parts[1] in PROBLEM_PACKAGES:
            others = {f"hw2lib.{p}" for p in PROBLEM_PACKAGES - {parts[1]}}
            bad += [f"{module} imports {name}" for name in _imports(path)
                    if any(name == o or name.startswith(o + ".") for o in others)]
    assert not bad, bad


def test_algorithms_do_not_import_plotting():
    """Only the plots modules, viz, the CLI and the notebook builder draw; algorithms never import them."""
    drawing = re.compile(r"^hw2lib\.(viz|(\w+\.)+plots|cli(\..*)?|build)$")
    bad = []
    for path, module in _hw2lib_modules():
        if drawing.match(module):
            continue
        bad += [f"{module} imports {name}" for name in _imports(path)
                if name.split(".")[0] == "matplotlib" or name == "hw2lib.viz"
                or re.match(r"hw2lib\.(\w+\.)+plots", name)]
    assert not bad, bad


def test_imports_run_downward():
    """sim and the shared base (camera, room, angles, paths) import no problem package, dataset, robot or ROS
    code; ros imports no problem package, dataset, robot or CLI code; the datasets (rendered with sim,
    written in the problems' file formats) import no robot, ROS, CLI or handout code; problem packages
    import no robot, ROS, sim, dataset, CLI or handout code."""
    base = {"hw2lib.camera", "hw2lib.room", "hw2lib.angles", "hw2lib.paths"}
    upper = {f"hw2lib.{p}" for p in PROBLEM_PACKAGES} | {"hw2lib.datasets", "hw2lib.robot", "hw2lib.ros",
                                                        "hw2lib.cli", "hw2lib.build"}
    bad = []
    for path, module in _hw2lib_modules():
        top = ".".join(module.split(".")[:2])
        if top in base or top == "hw2lib.sim":
            forbidden = upper
        elif top == "hw2lib.ros":  # the infrastructure under the robot's nodes knows none of them
            forbidden = upper - {"hw2lib.ros"}
        elif top == "hw2lib.datasets":
            forbidden = {"hw2lib.robot", "hw2lib.ros", "hw2lib.cli", "hw2lib.build", "hw2lib.handout"}
        elif top.split(".")[-1] in PROBLEM_PACKAGES:
            forbidden = {"hw2lib.robot", "hw2lib.ros", "hw2lib.sim", "hw2lib.datasets", "hw2lib.cli", "hw2lib.build"}
            if not module.endswith(".checks"):   # a problem's checks register with the handout's registry
                forbidden.add("hw2lib.handout")
        else:
            continue
        bad += [f"{module} imports {name}" for name in _imports(path)
                if any(name == f or name.startswith(f + ".") for f in forbidden)]
    assert not bad, bad


def _module_names() -> set[str]:
    return {module for _, module in _hw2lib_modules()}


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    """The absolute module name of `from ... import` in `module` (level 0: as written)."""
    if not node.level:
        return node.module or ""
    package = module.split(".") if is_package else module.split(".")[:-1]
    base = package[:len(package) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def _ancestors(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def _import_edges(path, module: str, known: set[str]) -> set[str]:
    """The hw2lib modules that importing `module` (or calling any of its functions) imports: every
    `import` and `from ... import` at any depth, relative ones resolved, `from p import m` counted as
    the module p.m where that is one, and the package `__init__`s an import runs on the way (except
    the importer's own packages, which run before it)."""
    is_package = path.name == "__init__.py"
    targets = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            source = _resolve(module, is_package, node)
            for alias in node.names:
                targets.add(f"{source}.{alias.name}" if f"{source}.{alias.name}" in known else source)
    own = set(_ancestors(module))
    edges = set()
    for target in targets:
        edges |= {t for t in [*_ancestors(target), target] if t in known and t not in own} | (
            {target} if target in own else set())  # an explicit import of its own package counts
    return edges - {module}


def _import_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the directed graph (its modules in order, the first repeated at the end), or None."""
    colour, stack = {}, []

    def visit(node):
        colour[node] = "grey"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if colour.get(nxt) == "grey":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in colour and (found := visit(nxt)):
                return found
        colour[node] = "black"
        stack.pop()
        return None

    for start in sorted(graph):
        if start not in colour and (found := visit(start)):
            return found
    return None


def test_import_cycle_finder_finds_a_cycle_and_resolves_relative_imports():
    assert _import_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _import_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    node = ast.parse("from ..ros import graph").body[0]
    assert _resolve("hw2lib.robot.detector", False, node) == "hw2lib.ros"
    assert _resolve("hw2lib.robot", True, ast.parse("from . import detector").body[0]) == "hw2lib.robot"


def test_hw2lib_has_no_import_cycle():
    """No module of hw2lib imports, directly or through others, itself: function-level imports count
    (a lazy import that must stay lazy goes through importlib or a module `__getattr__`)."""
    known = _module_names()
    graph = {module: _import_edges(path, module, known) for path, module in _hw2lib_modules()}
    cycle = _import_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


MAX_PARAMETERS = 10


def _parameter_count(node) -> int:
    """Parameters of a def: positional, keyword-only, and *args and **kwargs one each; a method's
    self or cls not counted."""
    a = node.args
    names = [p.arg for p in a.posonlyargs + a.args]
    count = len(names) + len(a.kwonlyargs) + (a.vararg is not None) + (a.kwarg is not None)
    return count - (bool(names) and names[0] in ("self", "cls"))


def test_parameter_count_counts_what_a_caller_can_pass():
    defs = ast.parse("def f(a, /, b, *c, d, **e): pass\nclass K:\n    def m(self, x): pass").body
    assert _parameter_count(defs[0]) == 5
    assert _parameter_count(defs[1].body[0]) == 1


def test_no_function_takes_more_than_10_parameters():
    many = [f"{p.relative_to(REPO_ROOT)}:{node.lineno} {node.name} ({_parameter_count(node)})"
            for p in sorted(HW2LIB.rglob("*.py")) for node in ast.walk(ast.parse(p.read_text()))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and _parameter_count(node) > MAX_PARAMETERS]
    assert not many, f"functions with more than {MAX_PARAMETERS} parameters (group them): " + "; ".join(many)


BEGIN = re.compile(r"^(\s*)### BEGIN SOLUTION \[(P[0-5] \([ivx]+\) [^\]]+)\] (\S.*)$")


def test_solution_regions_are_well_formed_and_stubbable():
    """Each region names its part, closes, and leaves valid Python when replaced by a raise (the handout)."""
    parts = {}
    for path in sorted(HW2LIB.rglob("*.py")):
        lines = path.read_text().splitlines()
        if not any(line.lstrip().startswith("### BEGIN SOLUTION") for line in lines):
            continue
        out, inside = [], None
        for n, line in enumerate(lines, 1):
            begin = BEGIN.match(line)
            if line.lstrip().startswith("### BEGIN SOLUTION"):
                assert begin and inside is None, f"{path.name}:{n}: malformed or nested BEGIN SOLUTION"
                inside = begin
                parts.setdefault(begin.group(2), []).append(f"{path.name}:{n}")
                out.append(f'{begin.group(1)}raise NotImplementedError("{begin.group(2)}: {begin.group(3)}")')
            elif line.lstrip().startswith("### END SOLUTION"):
                assert inside is not None and line.strip() == "### END SOLUTION", f"{path.name}:{n}: stray END"
                inside = None
            elif inside is None:
                out.append(line)
        assert inside is None, f"{path.name}: region {inside.group(2)} is not closed"
        ast.parse("\n".join(out), filename=f"{path.name} (student version)")
    repeated = {part: where for part, where in parts.items() if len(where) > 1}
    assert not repeated, f"one region per part: {repeated}"
    for part in ("P0 (v) get_ctrl_output", "P1 (ii) estimateHomography", "P2 (i) SplitLinesRecursive"):
        assert part in parts, f"no region for {part}"


def test_cli_commands_do_not_import_each_other():
    """Shared argument checks live in hw2lib.cli itself, below the command modules."""
    commands = {_module_name(p) for p in (HW2LIB / "cli").glob("*.py") if p.stem not in ("__init__", "__main__")}
    bad = [f"{_module_name(p)} imports {name}" for p in (HW2LIB / "cli").glob("*.py")
           for name in _imports(p) if name in commands and name != _module_name(p)]
    assert not bad, bad
