"""The layering, read from the sources' imports (ast, nothing imported): a ground floor (`cosim_common`) that imports
nothing of ours, the solvers above it that import only it and never each other, the master (`cosim`) on top that
sees each solver through its pre-flight face alone, and no import cycle between packages, subpackages included.
The faces' weight is measured in a process of its own."""
from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GROUND, MASTER, SOLVERS = "cosim_common", "cosim", ("dem_solver", "fem_solver")
OURS = (GROUND, MASTER) + SOLVERS


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """Every module of ours that `path` imports, at its top or inside a function, relative imports resolved."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            found.add(target)
            # `from package import module` imports the module
            found.update(f"{target}.{alias.name}" for alias in node.names)
    return {m for m in found if m.split(".")[0] in OURS}


def _sources() -> dict[str, set[str]]:
    modules = {}
    for top in OURS:
        for path in sorted((ROOT / top).rglob("*.py")):
            modules[_module_name(path)] = _imports(path)
    return modules


def _package_of(module: str, modules: dict) -> str:
    """The package a module belongs to (a package's own __init__ belongs to the package)."""
    is_package = any(m.startswith(module + ".") for m in modules)
    return module if is_package else module.rpartition(".")[0] or module


def _real(module: str, modules: dict) -> str | None:
    """`from a.b import c` names a.b.c whether c is a module or a name in a.b: the longest existing module."""
    while module and module not in modules:
        module = module.rpartition(".")[0]
    return module or None


def test_the_ground_floor_imports_nothing_of_ours():
    modules = _sources()
    bad = {m: sorted(i for i in imps if i.split(".")[0] != GROUND)
           for m, imps in modules.items() if m.split(".")[0] == GROUND}
    assert not {m: i for m, i in bad.items() if i}


def test_the_solvers_import_only_the_ground_floor_and_never_each_other():
    modules = _sources()
    for solver in SOLVERS:
        bad = {m: sorted(i for i in imps if i.split(".")[0] not in (GROUND, solver))
               for m, imps in modules.items() if m.split(".")[0] == solver}
        assert not {m: i for m, i in bad.items() if i}, solver


def _solver_modules_imported_by_the_master() -> dict[str, set[str]]:
    """Per module of the master, the solvers' modules it imports (`from dem_solver import x` imports
    dem_solver.x; `from dem_solver.x import y` imports dem_solver.x, y being a name in it or a module below)."""
    found = {}
    for path in sorted((ROOT / MASTER).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                names = ([f"{node.module}.{alias.name}" for alias in node.names] if node.module in SOLVERS
                         else [node.module])
            else:
                continue
            solver = {n for n in names if n.split(".")[0] in SOLVERS}
            if solver:
                found.setdefault(_module_name(path), set()).update(solver)
    return found


def test_the_master_sees_each_solver_through_its_pre_flight_face_only():
    """cosim imports dem_solver.preflight and fem_solver.preflight and nothing else of the solvers, and the
    faces (which stand in the solvers' packages) do not import the master."""
    faces = {f"{solver}.preflight" for solver in SOLVERS}
    bad = {m: sorted(i for i in imps if i not in faces and not any(i.startswith(f + ".") for f in faces))
           for m, imps in _solver_modules_imported_by_the_master().items()}
    assert not {m: i for m, i in bad.items() if i}
    modules = _sources()
    assert faces <= set(modules)
    assert not {face: sorted(i for i in modules[face] if i.split(".")[0] == MASTER) for face in faces
                if any(i.split(".")[0] == MASTER for i in modules[face])}


def test_the_faces_load_none_of_the_solvers_heavy_modules():
    """Every run's master loads the faces before its solvers start: numba, scipy and scikit-fem only where an
    answer needs them."""
    code = ("import sys, dem_solver.preflight, fem_solver.preflight; "
            "print(sorted(m for m in ('numba', 'scipy', 'skfem') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.stdout.strip() == "[]"


def _package_graph(modules: dict) -> dict[str, set[str]]:
    """Arrows between packages (subpackages are packages of their own): a package using its own subpackage is
    no arrow back, a subpackage using its parent's modules is one."""
    graph: dict[str, set[str]] = {}
    for module, imps in modules.items():
        here = _package_of(module, modules)
        for target in filter(None, (_real(t, modules) for t in imps)):
            there = _package_of(target, modules)
            if there != here and not there.startswith(here + "."):
                graph.setdefault(here, set()).add(there)
    return graph


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, str] = {}
    path: list[str] = []

    def visit(node):
        state[node] = "open"
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = "done"
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_no_import_cycle_between_packages():
    graph = _package_graph(_sources())
    tops = {}
    for src, targets in graph.items():
        for dst in targets:
            if src.split(".")[0] != dst.split(".")[0]:
                tops.setdefault(src.split(".")[0], set()).add(dst.split(".")[0])
    for level in (tops, graph):
        cycle = _find_cycle(level)
        assert cycle is None, " -> ".join(cycle)


def test_one_window_loop_for_every_shape():
    """The DEM has one window loop (dem_solver/engine.py), for spheres, polyhedra and both; its arrays reach it
    as records named by the state (dem_solver/records.py)."""
    loops = [f"{path.relative_to(ROOT).as_posix()}:{node.name}" for path in sorted((ROOT / "dem_solver").rglob("*.py"))
             for node in ast.walk(ast.parse(path.read_text()))
             if isinstance(node, ast.FunctionDef) and node.name == "advance_window"]
    assert loops == ["dem_solver/engine.py:advance_window"]


def test_the_dem_solver_is_its_set_up_its_advance_and_its_reports_each_a_module_of_its_own():
    """DemSolver (solver.py: the window, the records, checkpoints) stands on SetUp (solver_setup.py) and Reports
    (solver_reports.py); none of the three over 400 lines."""
    for path in ("dem_solver/solver.py", "dem_solver/solver_setup.py", "dem_solver/solver_reports.py"):
        classes = [node for node in ast.parse((ROOT / path).read_text()).body if isinstance(node, ast.ClassDef)]
        assert len(classes) == 1 and classes[0].end_lineno - classes[0].lineno < 400, path


def test_the_master_is_a_coupling_on_typed_clients_and_the_replies_are_declared_once():
    """Coupling (cosim/master.py) under 400 lines; it talks to each solver through its client
    (cosim/solver_clients.py), never the transport; every server answers with a reply declared once in
    cosim_common/replies.py, which the client reads back."""
    tree = ast.parse((ROOT / "cosim/master.py").read_text())
    (coupling,) = [node for node in tree.body if isinstance(node, ast.ClassDef) and node.name == "Coupling"]
    assert coupling.end_lineno - coupling.lineno < 400
    assert not [node for node in ast.walk(coupling) if isinstance(node, ast.Attribute) and node.attr == "transport"]
    for path in ("dem_solver/server.py", "fem_solver/server.py"):
        untyped = [node.lineno for node in ast.walk(ast.parse((ROOT / path).read_text()))
                   if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "Message"]
        assert not untyped, f"{path}: a reply built by hand at line {untyped[0]}"


# Functions of the DEM solver that still take more than MOST_ARGUMENTS arguments, with their counts: the laws'
# and the geometry's kernels of scalars (a contact's overlap, rate and direction; a triangle's corners), called
# per contact and inlined; a sphere's integration, inlined into the sphere loop, which reads its arrays out of
# the records once, before the loop (records read per sphere made the 8k bed slower); and the engine's window
# (its records and the two kernel switches, which numba prunes on only as arguments). The list only shrinks: a
# new kernel takes records (dem_solver/records.py).
MOST_ARGUMENTS = 11
LONG_ARGUMENT_LISTS = {
    "dem_solver/laws/volumetric.py:contact_force": 17,
    "dem_solver/laws/pair.py:contact_force": 14,
    "dem_solver/laws/coulomb.py:tangential_force": 12,
    "dem_solver/engine.py:advance_window": 12,
    "dem_solver/integrator.py:step_sphere": 13,
    "dem_solver/contacts/sphere_facet.py:closest_point": 12,
    "dem_solver/contacts/sphere_facet.py:_overlap": 12,
    "dem_solver/contacts/poly_poly.py:overlap": 12,
}


def test_kernels_take_records_and_the_long_argument_lists_only_shrink():
    """Every function of the DEM solver takes at most MOST_ARGUMENTS arguments but those listed, and those no
    more than listed; a listed one that got shorter comes off the list."""
    found = {}
    for path in sorted((ROOT / "dem_solver").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef) and len(node.args.args) > MOST_ARGUMENTS:
                found[f"{path.relative_to(ROOT).as_posix()}:{node.name}"] = len(node.args.args)
    grown = {name: count for name, count in found.items() if count > LONG_ARGUMENT_LISTS.get(name, MOST_ARGUMENTS)}
    assert not grown, f"take records (dem_solver/records.py): {grown}"
    shortened = sorted(set(LONG_ARGUMENT_LISTS) - set(found))
    assert not shortened, f"no longer long, take off LONG_ARGUMENT_LISTS: {shortened}"


# ---------------------------------------------------------------- kernels compiled without numba's CPython wrapper
def _jit_options(fn: ast.FunctionDef) -> dict | None:
    """The keyword options of fn's njit decorator (None: not compiled)."""
    for decorator in fn.decorator_list:
        call = decorator if isinstance(decorator, ast.Call) else None
        target = call.func if call else decorator
        if getattr(target, "id", getattr(target, "attr", "")) == "njit":
            return {k.arg: getattr(k.value, "value", None) for k in call.keywords} if call else {}
    return None


def _aliases(tree: ast.Module, module: str, is_package: bool) -> dict[str, str]:
    """Each name a file binds by an import, anywhere in it, to the dotted name it stands for."""
    package = module if is_package else module.rpartition(".")[0]
    found = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                found[alias.asname or alias.name.split(".")[0]] = alias.name if alias.asname else alias.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            for alias in node.names:
                found[alias.asname or alias.name] = f"{base}.{alias.name}"
    return found


def _dotted(node: ast.expr) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return None if head is None else f"{head}.{node.attr}"
    return None


def _python_calls() -> tuple[set[str], set[str]]:
    """What is called from Python (outside compiled functions) in our sources, the tests, the benchmarks and the
    configs' scripts: the dotted names of the calls whose names resolve through the imports, and the last names
    of those called on an object (`law.elastic_energy(...)`: any kernel of that name may be the one called)."""
    calls, on_objects = set(), set()
    for top in OURS + ("tests", "benchmarks", "configs"):
        for path in sorted((ROOT / top).rglob("*.py")):
            tree = ast.parse(path.read_text(), str(path))
            module = _module_name(path)
            aliases = _aliases(tree, module, path.name == "__init__.py")
            own = {node.name for node in tree.body if isinstance(node, ast.FunctionDef)}

            def visit(node, compiled):
                for child in ast.iter_child_nodes(node):
                    inside = compiled or (isinstance(child, ast.FunctionDef) and _jit_options(child) is not None)
                    if isinstance(child, ast.Call) and not compiled:
                        name = _dotted(child.func)
                        if name:
                            head, _, rest = name.partition(".")
                            if head in aliases:
                                calls.add(aliases[head] + (f".{rest}" if rest else ""))
                            elif head in own and not rest:
                                calls.add(f"{module}.{head}")
                            elif rest:
                                on_objects.add(name.rpartition(".")[2])
                    visit(child, inside)
            visit(tree, False)
    return calls, on_objects


def test_kernels_only_compiled_code_calls_have_no_python_wrapper_and_python_calls_none_of_them():
    """numba's CPython wrapper of a kernel unboxes every array of every record it takes, and compiling the
    wrappers was most of a cold compile (the press's 150 s, the sphere scenes' 44 s). So a kernel that only
    compiled code calls is built without one (no_cpython_wrapper=True), and a kernel with one is called from
    Python somewhere. Called from Python, a kernel without its wrapper crashes the interpreter: no Python code
    (the solvers', the master's, the tests', the benchmarks') may call one."""
    calls, on_objects = _python_calls()
    crashes, needless = [], []
    for path in sorted((ROOT / "dem_solver").rglob("*.py")):
        module = _module_name(path)
        for node in ast.walk(ast.parse(path.read_text())):
            options = _jit_options(node) if isinstance(node, ast.FunctionDef) else None
            if options is None:
                continue
            name = f"{module}.{node.name}"
            called = name in calls or node.name in on_objects
            if options.get("no_cpython_wrapper") and called:
                crashes.append(name)
            if not options.get("no_cpython_wrapper") and not called:
                needless.append(name)
    assert not crashes, f"called from Python but compiled without its wrapper: {crashes}"
    assert not needless, f"compiled with a CPython wrapper no Python code calls: {needless}"
