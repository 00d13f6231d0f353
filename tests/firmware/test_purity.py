"""firmware/ stays portable: no I/O or dynamic code (its imports: tests/test_boundaries.py), and
the controller's step path (``Controller.step``, every private ``Controller._*`` method and each
firmware function or method they call, followed through the source) has no ``try``, no recursion
and compares no strings: a C port's step runs in bounded time with no exceptions, and strings
are decided once, at construction."""

import ast
import pathlib
from typing import NamedTuple, Optional

import pytest

FIRMWARE = pathlib.Path(__file__).resolve().parents[2] / "firmware"
FILES = sorted(FIRMWARE.glob("*.py"))
#: What the step may call that is not firmware code (its builtins and ``math``).
OUTSIDE = {"min", "max", "abs", "int", "float", "bool", "round", "len", "range", "enumerate",
           "zip", "tuple", "isinstance"}


def test_there_are_firmware_modules() -> None:
    assert len(FILES) >= 10


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_module_does_not_call_builtins_with_side_effects(path: pathlib.Path) -> None:
    forbidden = {"open", "print", "input", "eval", "exec", "__import__"}
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            assert node.func.id not in forbidden, f"{path.name}:{node.lineno}"


class Fn(NamedTuple):
    module: str
    cls: Optional[str]
    node: ast.FunctionDef

    @property
    def name(self) -> str:
        return f"{self.module}.{self.cls + '.' if self.cls else ''}{self.node.name}"


class StepPath(NamedTuple):
    functions: dict[str, Fn]  # every function reached, by name
    calls: dict[str, set[str]]  # caller -> the firmware functions it calls
    unresolved: list[str]  # calls that may be firmware code the walk could not follow
    modules: dict[str, ast.Module]


def _module_names(tree: ast.Module, modules: dict[str, ast.Module]) -> dict[str, tuple]:
    """Each name a module can use for firmware code: ("module", m) or ("def", m, name)."""
    names: dict[str, tuple] = {}
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.module == "firmware":
            for alias in node.names:
                names[alias.asname or alias.name] = ("module", alias.name)
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("firmware."):
            for alias in node.names:
                names[alias.asname or alias.name] = ("def", node.module.split(".", 1)[1],
                                                     alias.name)
    return names


def _definition(modules: dict[str, ast.Module], module: str, name: str) -> Optional[ast.AST]:
    for node in modules[module].body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.name == name:
            return node
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(isinstance(t, ast.Name) and t.id == name for t in targets):
                return node.value
    return None


def _method(cls: ast.ClassDef, name: str) -> Optional[ast.FunctionDef]:
    return next((n for n in cls.body if isinstance(n, ast.FunctionDef) and n.name == name), None)


def _string_valued(node: Optional[ast.AST]) -> bool:
    """A str constant, or a tuple, list, set or dict of them (what ``in`` would search)."""
    if isinstance(node, ast.Constant):
        return isinstance(node.value, str)
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return bool(node.elts) and all(_string_valued(e) for e in node.elts)
    if isinstance(node, ast.Dict):
        return bool(node.keys) and all(_string_valued(k) for k in node.keys)
    return False


class _Walker:
    def __init__(self, modules: dict[str, ast.Module]) -> None:
        self.modules = modules
        self.names = {m: _module_names(tree, modules) for m, tree in modules.items()}
        self.method_names = {n.name for tree in modules.values() for c in tree.body
                             if isinstance(c, ast.ClassDef) for n in c.body
                             if isinstance(n, ast.FunctionDef)}
        self.path = StepPath({}, {}, [], modules)
        self.scopes: dict[str, dict[str, tuple]] = {}  # each function's names' kinds

    # What an expression is: ("class", module, ClassDef), ("fn", Fn), ("fns", [Fn]), None.
    def _named(self, module: str, name: str) -> Optional[tuple]:
        ref = self.names[module].get(name)
        if ref is not None and ref[0] == "module":
            return ("module", ref[1]) if ref[1] in self.modules else None
        where, what = (ref[1], ref[2]) if ref is not None else (module, name)
        if where not in self.modules:
            return None
        node = _definition(self.modules, where, what)
        if isinstance(node, ast.ClassDef):
            return ("class", where, node)
        if isinstance(node, ast.FunctionDef):
            return ("fn", Fn(where, None, node))
        if isinstance(node, ast.Dict):  # a table of functions (split.STRATEGIES)
            fns = [self._kind(where, v, {}) for v in node.values]
            if fns and all(f is not None and f[0] == "fn" for f in fns):
                return ("fns", [f[1] for f in fns])
        return ("value", where, node) if node is not None else None

    def _annotation(self, module: str, annotation: Optional[ast.AST]) -> Optional[tuple]:
        if isinstance(annotation, ast.Constant) and isinstance(annotation.value, str):
            annotation = ast.parse(annotation.value, mode="eval").body
        if isinstance(annotation, ast.Subscript):  # Optional[X]
            annotation = annotation.slice
        kind = self._kind(module, annotation, {}) if annotation is not None else None
        if kind is not None and kind[0] == "class":
            return ("instance", kind[1], kind[2])
        if isinstance(annotation, ast.Name) and annotation.id == "str":
            return ("str",)
        return None

    def _kind(self, module: str, node: Optional[ast.AST], scope: dict[str, tuple]
              ) -> Optional[tuple]:
        if isinstance(node, ast.Name):
            return scope[node.id] if node.id in scope else self._named(module, node.id)
        if isinstance(node, ast.Attribute):
            base = self._kind(module, node.value, scope)
            if base is not None and base[0] == "module":
                return self._named(base[1], node.attr)
            if base is not None and base[0] in ("instance", "class"):
                method = _method(base[2], node.attr)
                if method is not None:
                    return ("fn", Fn(base[1], base[2].name, method))
                return self._attribute(base[1], base[2], node.attr)
            return None
        if isinstance(node, ast.Call):
            kind = self._kind(module, node.func, scope)
            if kind is not None and kind[0] == "class":
                return ("instance", kind[1], kind[2])
            if kind is not None and kind[0] == "fn":
                return self._annotation(kind[1].module, kind[1].node.returns)
            return None
        if isinstance(node, ast.Subscript):  # an entry of a table of functions
            table = self._kind(module, node.value, scope)
            return table if table is not None and table[0] == "fns" else None
        return None

    def _attribute(self, module: str, cls: ast.ClassDef, attr: str) -> Optional[tuple]:
        """``self.attr``'s kind, from the class's annotations and its methods' assignments."""
        for node in cls.body:
            if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                    and node.target.id == attr):
                return self._annotation(module, node.annotation)
        for method in cls.body:
            if not isinstance(method, ast.FunctionDef):
                continue
            scope = self._scope(module, cls, method)
            for node in ast.walk(method):
                if (isinstance(node, ast.Assign) and len(node.targets) == 1
                        and isinstance(node.targets[0], ast.Attribute)
                        and isinstance(node.targets[0].value, ast.Name)
                        and node.targets[0].value.id == "self" and node.targets[0].attr == attr):
                    kind = self._kind(module, node.value, scope)
                    if kind is not None:
                        return kind
        return None

    def _scope(self, module: str, cls: Optional[ast.ClassDef], fn: ast.FunctionDef
               ) -> dict[str, tuple]:
        scope: dict[str, tuple] = {}
        args = fn.args.posonlyargs + fn.args.args + fn.args.kwonlyargs
        for i, arg in enumerate(args):
            if i == 0 and cls is not None and arg.arg == "self":
                scope["self"] = ("instance", module, cls)
            else:
                kind = self._annotation(module, arg.annotation)
                if kind is not None:
                    scope[arg.arg] = kind
        return scope

    def visit(self, fn: Fn) -> None:
        if fn.name in self.path.functions:
            return
        self.path.functions[fn.name] = fn
        cls = _definition(self.modules, fn.module, fn.cls) if fn.cls else None
        scope = self._scope(fn.module, cls, fn.node)
        calls = self.path.calls.setdefault(fn.name, set())
        for node in ast.walk(fn.node):  # local names bound once to a firmware object
            if (isinstance(node, ast.Assign) and len(node.targets) == 1
                    and isinstance(node.targets[0], ast.Name)
                    and node.targets[0].id not in scope):
                kind = self._kind(fn.module, node.value, scope)
                if kind is not None and kind[0] in ("instance", "str"):
                    scope[node.targets[0].id] = kind
        self.scopes[fn.name] = scope
        for node in ast.walk(fn.node):
            if not isinstance(node, ast.Call):
                continue
            kind = self._kind(fn.module, node.func, scope)
            callees: list[Fn] = []
            if kind is not None and kind[0] == "fn":
                callees = [kind[1]]
            elif kind is not None and kind[0] == "fns":
                callees = kind[1]
            elif kind is not None and kind[0] == "class":
                init = _method(kind[2], "__init__")
                callees = [Fn(kind[1], kind[2].name, init)] if init is not None else []
            elif isinstance(node.func, ast.Name) and node.func.id in OUTSIDE:
                pass
            elif (isinstance(node.func, ast.Attribute) and isinstance(node.func.value, ast.Name)
                  and node.func.value.id == "math"):
                pass
            elif not (isinstance(node.func, ast.Attribute)
                      and node.func.attr not in self.method_names):
                self.path.unresolved.append(f"{fn.module}.py:{node.lineno} "
                                            f"{ast.unparse(node.func)}(...) in {fn.name}")
            for callee in callees:
                calls.add(callee.name)
                self.visit(callee)


def step_path(modules: dict[str, ast.Module]) -> tuple[StepPath, _Walker]:
    walker = _Walker(modules)
    controller = _definition(modules, "controller", "Controller")
    assert isinstance(controller, ast.ClassDef)
    for node in controller.body:
        if isinstance(node, ast.FunctionDef) and (
                node.name == "step" or (node.name.startswith("_")
                                        and not node.name.startswith("__"))):
            walker.visit(Fn("controller", "Controller", node))
    return walker.path, walker


def tries(path: StepPath) -> list[str]:
    return [f"{fn.module}.py:{node.lineno} in {name}" for name, fn in path.functions.items()
            for node in ast.walk(fn.node) if isinstance(node, (ast.Try, ast.TryStar))]


def cycles(path: StepPath) -> list[str]:
    """Each function that can reach itself through the calls."""
    found = []
    for start in path.calls:
        seen, todo = set(), list(path.calls[start])
        while todo:
            name = todo.pop()
            if name == start:
                found.append(start)
                break
            if name not in seen:
                seen.add(name)
                todo.extend(path.calls.get(name, ()))
    return sorted(found)


def string_comparisons(path: StepPath, walker: _Walker) -> list[str]:
    """``==``, ``!=``, ``in`` or ``not in`` with a str constant (or a table of them, or a name
    annotated ``str``) on either side."""
    found = []
    for name, fn in path.functions.items():
        scope = walker.scopes[name]
        for node in ast.walk(fn.node):
            if not isinstance(node, ast.Compare) or not any(
                    isinstance(op, (ast.Eq, ast.NotEq, ast.In, ast.NotIn)) for op in node.ops):
                continue
            for side in (node.left, *node.comparators):
                kind = walker._kind(fn.module, side, scope)
                if (_string_valued(side) or kind == ("str",)
                        or (kind is not None and kind[0] == "value"
                            and _string_valued(kind[2]))):
                    found.append(f"{fn.module}.py:{node.lineno} {ast.unparse(node)} in {name}")
                    break
    return found


def _firmware() -> dict[str, ast.Module]:
    return {p.stem: ast.parse(p.read_text()) for p in FILES}


def _parsed(sources: dict[str, str]) -> dict[str, ast.Module]:
    return {name: ast.parse(text) for name, text in sources.items()}


#: A firmware in miniature with each fault the checks look for, reached as the real one is.
FLAWED = {
    "controller": (
        "from firmware import helpers\n"
        "from firmware.helpers import Filter\n"
        "class Controller:\n"
        "    def __init__(self, mode: str) -> None:\n"
        "        self._filter = Filter()\n"
        "        self._law = helpers.LAWS[mode]\n"
        "        self._fast = mode == 'fast'  # decided once: allowed\n"
        "    def step(self, x: float) -> float:\n"
        "        return self._phase(x) + self._law(x)\n"
        "    def _phase(self, x: float) -> float:\n"
        "        f = self._filter\n"
        "        return f.update(x)\n"),
    "helpers": (
        "MODES = ('a', 'b')\n"
        "class Filter:\n"
        "    def update(self, x: float) -> float:\n"
        "        try:\n"
        "            return 1.0 / x\n"
        "        except ZeroDivisionError:\n"
        "            return 0.0\n"
        "def countdown(n: int) -> int:\n"
        "    return 0 if n <= 0 else countdown(n - 1)\n"
        "def law_a(x: float, mode: str = 'a') -> float:\n"
        "    return x if mode not in MODES else float(countdown(3))\n"
        "LAWS = {'a': law_a}\n"),
}


def test_the_checks_find_a_try_recursion_and_string_comparisons_down_the_step_path() -> None:
    path, walker = step_path(_parsed(FLAWED))
    assert path.unresolved == []
    assert tries(path) == ["helpers.py:4 in helpers.Filter.update"]
    assert cycles(path) == ["helpers.countdown"]
    assert string_comparisons(path, walker) == [
        "helpers.py:11 mode not in MODES in helpers.law_a"]


def test_the_step_path_is_followed_into_every_firmware_call() -> None:
    """A call the walk cannot follow (to a method of some firmware class) would hide what it
    calls from the checks below: each must be resolved, or the walk taught to."""
    path, _ = step_path(_firmware())
    assert path.unresolved == []
    modules = {fn.module for fn in path.functions.values()}
    assert {"controller", "adc", "faults", "regen", "split", "speed_loop", "slip_control",
            "message_monitor", "e2e", "input_mapping", "soc"} <= modules
    assert "split.dcdc_split" in path.functions  # through the table the config selects from


def test_the_step_path_has_no_try() -> None:
    assert tries(step_path(_firmware())[0]) == []


def test_the_step_path_has_no_recursion() -> None:
    assert cycles(step_path(_firmware())[0]) == []


def test_the_step_path_compares_no_strings() -> None:
    assert string_comparisons(*step_path(_firmware())) == []
