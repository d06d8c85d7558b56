"""The core's layout: its import graph, read from the source with ast (nothing is imported).

* no import cycle between the core's modules (a subpackage's ``__init__`` runs before any of its
  modules, so importing ``..model.chain`` also depends on ``model/__init__``);
* no import inside a function, except of an optional third-party dependency;
* the subpackages form layers: a module imports only from its own layer or the layers below, and
  the reference oracles are used by the tests and the package's top level only.
"""

import ast
import os

import manipulator_kinematics

PACKAGE = 'manipulator_kinematics'
ROOT = os.path.dirname(os.path.abspath(manipulator_kinematics.__file__))

# optional third-party dependencies a function may import (the feature is off without them)
OPTIONAL_DEPENDENCIES = {'ruckig', 'numba'}

# lowest first; a module may import from its own layer and the ones before it
LAYERS = (
    ('errors', 'spatial', 'settings'),
    ('model', 'robots'),
    ('kinematics',),
    ('dynamics',),
    ('kernels',),
    ('control',),
    ('collision',),
    ('servo',),
    ('reference',),
)


def _modules():
    """Dotted name -> (path, is_package) of every module of the core."""
    out = {}
    for folder, _, files in os.walk(ROOT):
        for name in files:
            if not name.endswith('.py'):
                continue
            rel = os.path.relpath(os.path.join(folder, name), ROOT)[: -len('.py')]
            parts = [PACKAGE] + rel.split(os.sep)
            is_package = parts[-1] == '__init__'
            if is_package:
                parts = parts[:-1]
            out['.'.join(parts)] = (os.path.join(folder, name), is_package)
    return out


MODULES = _modules()


def _imports(module):
    """(target module, line, inside a function) of every import of ``module`` into the core, and
    (top-level name, line) of every function-local import of anything outside it."""
    path, is_package = MODULES[module]
    tree = ast.parse(open(path, encoding='utf-8').read(), path)
    package = module if is_package else module.rpartition('.')[0]
    core, external = [], []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            local = in_function or isinstance(
                child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)
            )
            if isinstance(child, ast.Import):
                for alias in child.names:
                    if alias.name.split('.')[0] == PACKAGE:
                        core.append((alias.name, child.lineno, in_function))
                    elif in_function:
                        external.append((alias.name.split('.')[0], child.lineno))
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package.split('.')
                    base = base[: len(base) - (child.level - 1)]
                    target = '.'.join(base + ([child.module] if child.module else []))
                else:
                    target = child.module or ''
                if target.split('.')[0] != PACKAGE:
                    if in_function:
                        external.append((target.split('.')[0], child.lineno))
                    continue
                for alias in child.names:
                    sub = f'{target}.{alias.name}'
                    core.append((sub if sub in MODULES else target, child.lineno, in_function))
            visit(child, local)

    visit(tree, False)
    return core, external


def _dependencies(module):
    """The core modules ``module`` needs loaded: each import's target and the packages above it
    (the root package excepted: it is the one importing everything; so are the module's own
    packages, which are loading already when it runs)."""
    out = set()
    for target, _, _ in _imports(module)[0]:
        parts = target.split('.')
        for k in range(2, len(parts) + 1):
            name = '.'.join(parts[:k])
            # its own packages are loading already when a module runs
            if name in MODULES and name != module and not module.startswith(name + '.'):
                out.add(name)
        if target == PACKAGE:
            out.add(PACKAGE)
    return out


def _layer(module):
    parts = module.split('.')
    if len(parts) < 2:
        return None
    for rank, names in enumerate(LAYERS):
        if parts[1] in names:
            return rank
    raise AssertionError(f'{module} is in no layer of test_layout.LAYERS; add its subpackage')


def test_the_core_has_its_subpackages():
    for name in ('model', 'kinematics', 'kernels', 'dynamics', 'control', 'servo', 'reference'):
        assert MODULES.get(f'{PACKAGE}.{name}', (None, False))[1], f'{name}/ is not a package'
    assert os.path.isfile(os.path.join(ROOT, 'robots', 'ur5e.urdf'))


def _find_cycle(graph):
    """One import cycle of ``graph`` (module -> the modules it needs) as a path, or None."""
    state = {}  # 1: on the current path, 2: done
    path = []

    def walk(m):
        state[m] = 1
        path.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                return path[path.index(d) :] + [d]
            if d not in state:
                found = walk(d)
                if found:
                    return found
        path.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state:
            found = walk(m)
            if found:
                return found
    return None


def test_no_import_cycle():
    cycle = _find_cycle({m: _dependencies(m) for m in MODULES if m != PACKAGE})
    assert cycle is None, 'import cycle: ' + ' -> '.join(cycle)


def test_no_function_local_imports_but_optional_dependencies():
    found = []
    for module in sorted(MODULES):
        core, external = _imports(module)
        found += [f'{module}:{line} imports {t}' for t, line, local in core if local]
        found += [
            f'{module}:{line} imports {name}'
            for name, line in external
            if name not in OPTIONAL_DEPENDENCIES
        ]
    assert not found, 'function-local imports:\n' + '\n'.join(found)


def test_layers_point_down_only():
    found = []
    for module in sorted(MODULES):
        here = _layer(module)
        if here is None:
            continue
        for target in _dependencies(module):
            there = _layer(target)
            if there is None:
                found.append(f'{module} imports the package root')
            elif there > here:
                found.append(f'{module} (layer {here}) imports {target} (layer {there})')
    assert not found, 'imports that climb the layers:\n' + '\n'.join(found)


def test_the_walk_sees_cycles_and_local_imports(tmp_path):
    """The walker itself: two modules that import each other (one of them inside a function,
    the way a cycle hides) and a function-local standard-library import are all seen."""
    (tmp_path / 'zz_a.py').write_text(
        'from .spatial import skew\n\n\ndef f():\n    from .zz_b import y\n    import json\n'
    )
    (tmp_path / 'zz_b.py').write_text('from .zz_a import f\n')
    saved = dict(MODULES)
    try:
        MODULES[f'{PACKAGE}.zz_a'] = (str(tmp_path / 'zz_a.py'), False)
        MODULES[f'{PACKAGE}.zz_b'] = (str(tmp_path / 'zz_b.py'), False)
        core, external = _imports(f'{PACKAGE}.zz_a')
        assert (f'{PACKAGE}.spatial', 1, False) in core
        assert (f'{PACKAGE}.zz_b', 5, True) in core
        assert external == [('json', 6)]
        graph = {m: _dependencies(m) for m in (f'{PACKAGE}.zz_a', f'{PACKAGE}.zz_b')}
        assert set(_find_cycle(graph)) == {f'{PACKAGE}.zz_a', f'{PACKAGE}.zz_b'}
    finally:
        MODULES.clear()
        MODULES.update(saved)
