"""The parameters of a function read from its source file, without importing it.

Importing a training function imports torch, which takes seconds; the command line only needs the names and
defaults of its parameters to check the flags, so that a typo is answered at once
(``python -m spinup_lite.run ppo --clip 0.1``). The file is parsed, not run: a default that is a literal
(``0.99``, ``(64, 64)``, ``dict()``, ``int(1e6)``) is computed, any other (``core.MLPActorCritic``) becomes a
:class:`CodeDefault`, which stands for "a Python object given in code" (a class or function).
"""
import ast
import inspect


class CodeDefault:
    """A default that is code (a class, a function), not a literal; ``text`` is how the source writes it.

    It is callable, like the object it stands for, so a check that asks ``callable(default)`` gets the same
    answer as with the real default.
    """

    def __init__(self, text):
        self.text = text

    def __call__(self, *args, **kwargs):
        raise TypeError("%s was read from the source, not imported" % self.text)

    def __repr__(self):
        return self.text


def _value(node):
    """The value of a default's expression, as far as it is a literal (else a CodeDefault)."""
    try:
        return ast.literal_eval(node)
    except ValueError:
        pass
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("dict", "int", "float"):
        try:
            args = [ast.literal_eval(arg) for arg in node.args]
            kwargs = {keyword.arg: ast.literal_eval(keyword.value) for keyword in node.keywords if keyword.arg}
        except ValueError:
            return CodeDefault(ast.unparse(node))
        return {"dict": dict, "int": int, "float": float}[node.func.id](*args, **kwargs)
    return CodeDefault(ast.unparse(node))


def read_parameters(path, function_name):
    """``{name: inspect.Parameter}`` of the top-level function ``function_name`` in the file ``path``.

    The same names, order and kinds as ``inspect.signature(function).parameters``; defaults as described in
    the module docstring.

    Raises:
        LookupError: the file has no top-level function of that name.
    """
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), filename=path)
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and node.name == function_name:
            break
    else:
        raise LookupError("%s defines no function %s" % (path, function_name))
    args = node.args
    kind = inspect.Parameter
    positional = [(arg, kind.POSITIONAL_ONLY) for arg in args.posonlyargs] + \
                 [(arg, kind.POSITIONAL_OR_KEYWORD) for arg in args.args]
    defaults = [kind.empty] * (len(positional) - len(args.defaults)) + [_value(d) for d in args.defaults]
    parameters = [kind(arg.arg, how, default=default) for (arg, how), default in zip(positional, defaults)]
    if args.vararg is not None:
        parameters.append(kind(args.vararg.arg, kind.VAR_POSITIONAL))
    for arg, default in zip(args.kwonlyargs, args.kw_defaults):
        parameters.append(kind(arg.arg, kind.KEYWORD_ONLY, default=kind.empty if default is None else _value(default)))
    if args.kwarg is not None:
        parameters.append(kind(args.kwarg.arg, kind.VAR_KEYWORD))
    return {parameter.name: parameter for parameter in parameters}
