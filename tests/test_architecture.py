"""The architecture's rules, checked on the import graph and the files themselves."""

import ast
from pathlib import Path

import rtdic

PACKAGE = Path(rtdic.__file__).parent
MAX_LINES = 420

#: What each layer may import from rtdic (besides itself). ``rtdic.errors`` and
#: ``rtdic.validation`` are allowed everywhere.
ALLOWED = {
    "law": set(),
    "jit": set(),
    "model": {"jit", "law"},
    "controllers": {"jit", "law", "model"},
    "sim": {"jit", "law", "model", "controllers"},
    "robot_io": {"jit", "law", "model", "controllers", "sim"},
    "experiments": {"jit", "law", "model", "controllers", "sim", "robot_io"},
    "viz": {"model", "experiments"},
    "cli": {"experiments", "viz", "jit", "model", "robot_cli"},
    "robot_cli": {"experiments", "robot_io", "controllers"},
    # the registry of second implementations names both sides of each pair (in strings)
    "twins": {"jit", "law", "model", "controllers", "sim"},
}
BASE = {"errors", "validation", "views"}


def _module_name(path):
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path):
    """The rtdic modules ``path`` imports at run time (``TYPE_CHECKING`` blocks excluded)."""
    tree = ast.parse(path.read_text())
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.dump(node.test):
            skip.update(id(n) for n in ast.walk(node))
    out = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("rtdic"))
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("rtdic"):
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return out


def _graph():
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    return {name: {m for m in _imports(path) if m in modules} for name, path in modules.items()}


def _layer(module):
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "rtdic"


def test_layers_import_only_what_they_may():
    """Law and jit import nothing of rtdic but errors/validation; sim never imports I/O, etc."""
    bad = []
    for mod, deps in _graph().items():
        layer = _layer(mod)
        if layer not in ALLOWED:
            continue
        for dep in deps:
            other = _layer(dep)
            if other not in ({layer} | BASE | ALLOWED[layer]):
                bad.append(f"{mod} -> {dep}")
    assert not bad, "\n".join(sorted(bad))


def test_no_import_cycles():
    """The run-time import graph of rtdic's modules has no cycle (``__init__`` re-exports aside)."""
    graph = {m: {d for d in deps if not m.startswith(d + ".") and d != m}
             for m, deps in _graph().items()}
    state, stack, cycles = {}, [], []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in graph.get(m, ()):
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m)
    assert not cycles, cycles


def test_no_late_imports_inside_functions():
    """Imports of rtdic sit at module level: no cycle hides behind a late import (CLI aside)."""
    lazy_ok = {"rtdic.cli", "rtdic.robot_cli"}  # the CLI imports a command's modules when run
    bad = []
    for path in PACKAGE.rglob("*.py"):
        name = _module_name(path)
        if name in lazy_ok:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                for inner in ast.walk(node):
                    if (isinstance(inner, ast.ImportFrom) and inner.module
                            and inner.module.startswith("rtdic")):
                        bad.append(f"{name}: {inner.module} in {node.name}()")
    assert not bad, bad


def test_modules_stay_short():
    """Every module is under ~400 lines."""
    long = {str(p.relative_to(PACKAGE)): n for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, long


def test_package_ships_type_information():
    """``py.typed`` marks the package as typed (PEP 561)."""
    assert (PACKAGE / "py.typed").exists()


def _non_doc_strings(tree):
    """The string constants of a module that are not docstrings."""
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docs.add(id(body[0].value))
    return [n.value for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


def test_no_module_names_a_layer_it_may_not_import_in_a_string():
    """A dotted name in a string is a dependency the import graph cannot see: same rules.

    (Kernel source modules mark themselves, ``KERNEL_SOURCE = True``; ``rtdic.jit`` finds
    them without naming them.)
    """
    import re

    bad = []
    for path in PACKAGE.rglob("*.py"):
        mod = _module_name(path)
        layer = _layer(mod)
        if layer not in ALLOWED:
            continue
        for text in _non_doc_strings(ast.parse(path.read_text())):
            for other in re.findall(r"\brtdic\.([a-z_]+)", text):
                if other not in ({layer} | BASE | ALLOWED[layer]):
                    bad.append(f"{mod}: {text[:60]!r}")
    assert not bad, "\n".join(sorted(set(bad)))


def test_every_kernel_source_is_found():
    """Every module that says ``KERNEL_SOURCE = True`` is one ``rtdic.jit`` finds."""
    from importlib import import_module

    from rtdic.jit import source_modules

    marked = {_module_name(p) for p in PACKAGE.rglob("*.py")
              if "\nKERNEL_SOURCE = True" in p.read_text()}
    assert marked == set(source_modules())
    for name in marked:
        assert import_module(name).KERNEL_SOURCE is True


def test_no_text_points_outside_the_repository():
    """No module or test names a path outside the repository (the design notes, a home)."""
    import re

    outside = re.compile("|".join(("[.][.]/" + "shared", "/" + "work/", "/" + "home/")))
    bad = [str(p) for folder in (PACKAGE, PACKAGE.parent / "tests")
           for p in folder.rglob("*.py") if outside.search(p.read_text())]
    assert not bad, bad
