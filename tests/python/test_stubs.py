"""The type stubs shipped beside the module (parzsweep/__init__.pyi, PEP 561's py.typed) held
to the module itself: the same public names, and for each function the same parameters in the
same order with the same defaults, wherever the stub writes a default (`...` stands for one
that depends on the machine)."""
import ast
import os

import parzsweep

PACKAGE = os.path.dirname(parzsweep.__file__)


def stub():
    with open(os.path.join(PACKAGE, "__init__.pyi")) as f:
        tree = ast.parse(f.read())
    functions = {n.name: n.args for n in tree.body if isinstance(n, ast.FunctionDef)}
    values = {n.target.id for n in tree.body if isinstance(n, ast.AnnAssign)}
    return functions, values


def module_args(function):
    """pybind11's signature line, `name(a: T = default, ...) -> R`, parsed as a Python def."""
    line = function.__doc__.split("\n")[0]
    inside = line[line.index("(") + 1:line.rindex(") ->")]
    return ast.parse(f"def f({inside}): pass").body[0].args


def defaults_by_name(args):
    names = [a.arg for a in args.args]
    return dict(zip(names[len(names) - len(args.defaults):], args.defaults))


def test_the_stubs_are_shipped_with_the_package():
    assert os.path.isfile(os.path.join(PACKAGE, "py.typed"))
    functions, values = stub()
    public = set(parzsweep.__all__)
    assert set(functions) | (values & public) == public, "names in __all__ and in the stub differ"


def test_each_function_has_the_stubs_parameters_and_defaults():
    functions, _ = stub()
    for name, stub_args in functions.items():
        real = module_args(getattr(parzsweep, name))
        assert [a.arg for a in stub_args.args] == [a.arg for a in real.args], name
        real_defaults = defaults_by_name(real)
        for arg, default in defaults_by_name(stub_args).items():
            assert arg in real_defaults, f"{name}({arg}): a default in the stub, none in the module"
            if isinstance(default, ast.Constant) and default.value is Ellipsis:
                continue
            assert ast.literal_eval(default) == ast.literal_eval(real_defaults[arg]), f"{name}({arg})"
        assert set(real_defaults) == set(defaults_by_name(stub_args)), f"{name}: defaulted parameters differ"
