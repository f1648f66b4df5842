"""The parameters the command line reads from an algorithm's source (to check flags before importing torch)
are the function's own: same names, order and kinds, equal literal defaults, callables where the default is
code."""
import inspect

import pytest

import spinup_lite
from spinup_lite import run
from spinup_lite.utils.static_signature import CodeDefault, read_parameters


@pytest.mark.parametrize("algo", spinup_lite.ALGOS)
def test_read_from_the_source_equals_inspect_signature(algo, monkeypatch):
    monkeypatch.delitem(vars(spinup_lite), algo, raising=False)   # not imported: read from the file
    static = run.algorithm_parameters(algo)
    real = inspect.signature(getattr(spinup_lite, algo)).parameters
    assert list(static) == list(real)
    for name, parameter in static.items():
        assert parameter.kind == real[name].kind, name
        if isinstance(parameter.default, CodeDefault):
            assert callable(real[name].default), name
        else:
            assert parameter.default == real[name].default, name
            assert type(parameter.default) is type(real[name].default), name


def test_defaults_that_are_literals_calls_or_code(tmp_path):
    source = tmp_path / "f.py"
    source.write_text("import x\n"
                      "def f(a, b=1e6, c=int(1e6), d=dict(e=1), *args, g=x.Y, h, **kw):\n    pass\n")
    parameters = read_parameters(str(source), "f")
    assert list(parameters) == ["a", "b", "c", "d", "args", "g", "h", "kw"]
    assert parameters["a"].default is inspect.Parameter.empty
    assert parameters["b"].default == 1e6 and parameters["c"].default == 1000000
    assert type(parameters["c"].default) is int and parameters["d"].default == {"e": 1}
    assert isinstance(parameters["g"].default, CodeDefault) and repr(parameters["g"].default) == "x.Y"
    assert callable(parameters["g"].default)
    assert parameters["h"].kind == inspect.Parameter.KEYWORD_ONLY and parameters["h"].default is inspect.Parameter.empty
    with pytest.raises(LookupError):
        read_parameters(str(source), "nope")
