"""The package's layout tells the pipeline: sizes, import direction, private names.

Static checks of ``sftc/`` (its source read with :mod:`ast`; nothing is imported but
``sftc`` itself, for its curated names):

- no module over 800 lines and no function over 150 lines (docstring included), except
  the compiled kernels listed in ``LONG_KERNELS``, whose docstring says why;
- no import circle between sftc's modules: every ``import`` counts, module-level or
  deferred inside a function, and so does every string that names an sftc module (the
  lazy names of ``sftc/__init__.py``, modules imported by ``importlib``);
- the case study (``sftc.casestudy``) is imported by no module of the library; only the
  applications on top of it (campaigns, their benchmark command, the command line) and
  the package's lazy names reach it;
- a name with a leading underscore is used only in the module that defines it, or, when
  that module is itself private (``_validate``, ``plants/mmp/_physics``), inside its
  package.
"""

import ast
import pathlib

import pytest

import sftc

ROOT = pathlib.Path(sftc.__file__).parent
MAX_MODULE_LINES = 800
MAX_FUNCTION_LINES = 150
#: compiled kernels allowed to be long, each explaining why in its docstring
LONG_KERNELS = {("sftc._kernels", "_closed_loop_linear")}
#: modules on top of the case study: they may import it (and nothing in the library may)
APPLICATIONS = ("sftc.casestudy", "sftc.campaign", "sftc.benchmark", "sftc.cli")


def _modules():
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()
TREES = {name: ast.parse(path.read_text(), str(path)) for name, path in MODULES.items()}


def _is_package(name):
    return MODULES[name].name == "__init__.py"


def _resolve(module, level, name):
    """The absolute module of a (relative) ``from`` import in ``module``."""
    if level == 0:
        return name
    base = module.split(".")
    if not _is_package(module):
        base = base[:-1]
    base = base[:len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def _owner(target):
    """The sftc module that ``target`` (a module or module.attribute) lives in."""
    while target and target not in MODULES:
        target = target.rpartition(".")[0]
    return target or None


def _imports(module):
    """(imported sftc module, imported name or None, line) for every import of module."""
    out = []
    for node in ast.walk(TREES[module]):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "sftc":
                    out.append((_owner(alias.name), None, node.lineno))
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(module, node.level, node.module)
            if base.split(".")[0] != "sftc":
                continue
            for alias in node.names:
                full = f"{base}.{alias.name}"
                if full in MODULES:
                    out.append((full, None, node.lineno))
                else:
                    out.append((_owner(base), alias.name, node.lineno))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and node.value in MODULES and "." in node.value:
            # a submodule named in a string ("sftc.x"): a lazy or importlib import
            out.append((node.value, None, node.lineno))
    return [(t, n, line) for t, n, line in out if t is not None and t != module]


GRAPH = {m: {t for t, _, _ in _imports(m)} for m in MODULES}


def _function_lengths():
    for module, tree in TREES.items():
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield module, node, node.end_lineno - node.lineno + 1


def test_no_module_over_800_lines():
    big = {m: len(p.read_text().splitlines()) for m, p in MODULES.items()}
    assert {m: n for m, n in big.items() if n > MAX_MODULE_LINES} == {}


def test_no_function_over_150_lines_but_explained_kernels():
    long = {(m, f.name): n for m, f, n in _function_lengths() if n > MAX_FUNCTION_LINES}
    assert set(long) <= LONG_KERNELS, long
    for module, node, _ in _function_lengths():
        if (module, node.name) in LONG_KERNELS:
            assert "Why one long function" in (ast.get_docstring(node) or ""), node.name


def _cycles(graph):
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_cycle_finder_finds_a_circle():
    # the oracle of the next test: a circle through a deferred import is found
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circles():
    assert _cycles(GRAPH) == []


def _in(module, package):
    return module == package or module.startswith(package + ".")


def test_library_never_imports_the_case_study():
    bad = sorted((m, line) for m in MODULES for t, _, line in _imports(m)
                 if _in(t, "sftc.casestudy") and m != "sftc"
                 and not any(_in(m, app) for app in APPLICATIONS))
    assert bad == []


def _private(name):
    return name.startswith("_") and not name.startswith("__")


def _allowed(user, owner):
    """May ``user`` use an underscore name of ``owner``?"""
    if user == owner:
        return True
    # a private module's names (and the module itself) are its package's
    package, _, leaf = owner.rpartition(".")
    return _private(leaf) and _in(user, package)


def _private_uses(module):
    """(owner, name, line): underscore names of other modules that ``module`` uses."""
    uses = []
    aliases = {}
    for target, name, line in _imports(module):
        leaf = target.rpartition(".")[2]
        if name is not None and _private(name):
            uses.append((target, name, line))
        if _private(leaf) and not _allowed(module, target):
            uses.append((target.rpartition(".")[0], leaf, line))
    tree = TREES[module]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("sftc"):
                    key = alias.asname or alias.name.split(".")[0]
                    aliases[key] = alias.name if alias.asname else "sftc"
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(module, node.level, node.module)
            for alias in node.names:
                if f"{base}.{alias.name}" in MODULES:
                    aliases[alias.asname or alias.name] = f"{base}.{alias.name}"
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr):
            chain, value = [], node.value
            while isinstance(value, ast.Attribute):
                chain.append(value.attr)
                value = value.value
            if isinstance(value, ast.Name) and value.id in aliases:
                owner = ".".join([aliases[value.id]] + chain[::-1])
                if owner in MODULES:
                    uses.append((owner, node.attr, node.lineno))
    return [(o, n, line) for o, n, line in uses if not _allowed(module, o)]


def test_private_names_stay_home():
    bad = {m: uses for m in MODULES if (uses := _private_uses(m))}
    assert bad == {}


def test_private_name_finder_sees_attribute_and_from_imports():
    # the oracle of the previous test, on a made-up module
    TREES["sftc._probe"] = ast.parse(
        "from .faults import _hidden\nfrom . import simulate\n"
        "def f():\n    return simulate._batch, _hidden\n")
    MODULES["sftc._probe"] = MODULES["sftc._validate"]
    try:
        found = {(o, n) for o, n, _ in _private_uses("sftc._probe")}
    finally:
        del TREES["sftc._probe"], MODULES["sftc._probe"]
    assert found == {("sftc.faults", "_hidden"), ("sftc.simulate", "_batch")}


@pytest.mark.parametrize("name", ["reproduce", "Scenario", "paper_scenario", "load_campaign",
                                  "design_uio_bank", "UIOBank", "MMPPlant"])
def test_public_names_keep_working(name):
    import importlib

    if name == "MMPPlant":  # the case study's names, from the case-study package
        assert importlib.import_module("sftc.casestudy").MMPPlant is not None
    else:
        assert getattr(sftc, name) is not None


def test_package_docstring_reads_as_the_pipeline():
    # the top-level modules of the pipeline appear in the package docstring in order
    order = ["plants", "descriptor", "conditions", "design", "observer", "detection",
             "isolation", "bank", "residual_tests", "simulate", "metrics"]
    doc = sftc.__doc__
    where = [doc.find(f"sftc.{m}") for m in order]
    assert -1 not in where, dict(zip(order, where))
    assert where == sorted(where), dict(zip(order, where))
