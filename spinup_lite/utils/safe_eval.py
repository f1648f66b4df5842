"""Turn a command-line value (a string) into a Python value, without ever running it as code.

The original Spinning Up passed every command-line value through ``eval()``. That is convenient
(``--hid [64,64]`` becomes a list, ``--act tf.nn.relu`` becomes a function) but it also runs whatever a
value happens to contain. :func:`safe_eval` keeps the convenience and drops the danger:

* Python literals are parsed: numbers, strings, lists, tuples, dicts, sets, ``True``/``False``/``None``,
  and ``dict(key=value, ...)`` written with keyword arguments only.
* Dotted names of torch activation classes are looked up: ``torch.nn.ReLU``, ``nn.Tanh``,
  ``torch.nn.modules.activation.ELU``. Nothing is imported apart from torch itself.
* Any other text (``CartPole-v1``, ``npg``, ``auto``) is kept as a plain string.
* Text that looks like code which would *do* something (a function call such as
  ``__import__('os').system('ls')`` or ``nn.ReLU()``, or a ``lambda``) is refused with a
  :class:`~spinup_lite.utils.errors.UserError`; it is parsed to find that out, never executed.

:func:`activation_path` goes the other way, from an activation class to the dotted name that
:func:`safe_eval` accepts, so that a launch can be written to JSON and read back.
"""
import ast
import difflib

from spinup_lite.utils.errors import UserError

# Prefixes under which a dotted name is looked up as a torch.nn class. Anything else is just text.
_NN_PREFIXES = ("torch.nn.modules.activation.", "torch.nn.", "nn.")
# Prefixes that mean "the user meant a torch (or TensorFlow) object" even when we cannot accept it.
_FRAMEWORK_ROOTS = ("torch", "nn", "F", "tf")


class _NotALiteral(Exception):
    """Raised inside the evaluator when the text is not a literal: the caller keeps it as a string."""


def activation_classes():
    """All activation classes torch.nn offers, by name: ``{'ReLU': torch.nn.ReLU, 'Tanh': ..., ...}``.

    These are the ``torch.nn.Module`` subclasses defined in ``torch.nn.modules.activation``, plus
    ``torch.nn.Identity`` (a "no activation" choice).
    """
    import torch.nn as nn
    import torch.nn.modules.activation as activation_module

    classes = {}
    for name in dir(activation_module):
        obj = getattr(activation_module, name)
        if (isinstance(obj, type) and issubclass(obj, nn.Module) and obj is not nn.Module
                and getattr(nn, name, None) is obj):
            classes[name] = obj
    classes["Identity"] = nn.Identity
    return classes


def activation_path(obj):
    """``torch.nn.ReLU`` -> ``'torch.nn.ReLU'``; None if ``obj`` is not a torch.nn activation class."""
    for name, cls in activation_classes().items():
        if obj is cls:
            return "torch.nn." + name
    return None


def _dotted_name(node):
    """``a.b.c`` written as Name/Attribute nodes -> ``'a.b.c'``; None for any other expression."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    parts.append(node.id)
    return ".".join(reversed(parts))


def _suggest_activation(word):
    """The activation class whose name is closest to ``word`` (``relu`` -> ``ReLU``), or None."""
    classes = activation_classes()
    by_simple_name = {name.lower(): name for name in classes}
    simple = word.replace("_", "").lower()
    if simple in by_simple_name:
        return by_simple_name[simple]
    close = difflib.get_close_matches(simple, list(by_simple_name), n=1)
    return by_simple_name[close[0]] if close else None


def _resolve_name(dotted):
    """Look up a dotted name: a torch.nn activation class, a helpful error, or _NotALiteral (plain text)."""
    for prefix in _NN_PREFIXES:
        if dotted.startswith(prefix) and "." not in dotted[len(prefix):]:
            cls = activation_classes().get(dotted[len(prefix):])
            if cls is not None:
                return cls
    root, _, last = dotted.rpartition(".")
    if "." in dotted and dotted.split(".")[0] in _FRAMEWORK_ROOTS:
        suggestion = _suggest_activation(last)
        hint = (" e.g. torch.nn.%s" % suggestion) if suggestion else ""
        if dotted.startswith("tf."):
            raise UserError("%s is a TensorFlow name from the original Spinning Up; here give a torch.nn "
                            "activation class instead,%s" % (dotted, hint))
        raise UserError("%s is not a torch.nn activation class; only those (and literals) can be given on "
                        "the command line,%s" % (dotted, hint or " e.g. torch.nn.ReLU"))
    raise _NotALiteral(dotted)


def _evaluate(node):
    """Evaluate an expression node that may only hold literals and activation names."""
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        operand = _evaluate(node.operand)
        if isinstance(operand, (int, float, complex)) and not isinstance(operand, bool):
            return -operand if isinstance(node.op, ast.USub) else operand
        raise _NotALiteral()
    if isinstance(node, ast.List):
        return [_evaluate(item) for item in node.elts]
    if isinstance(node, ast.Tuple):
        return tuple(_evaluate(item) for item in node.elts)
    if isinstance(node, ast.Set):
        return {_evaluate(item) for item in node.elts}
    if isinstance(node, ast.Dict):
        if any(key is None for key in node.keys):  # {**other}: unpacking needs a name to be looked up
            raise _NotALiteral()
        return {_evaluate(key): _evaluate(value) for key, value in zip(node.keys, node.values)}
    if _is_dict_call(node):
        return {keyword.arg: _evaluate(keyword.value) for keyword in node.keywords}
    dotted = _dotted_name(node)
    if dotted is not None and "." in dotted:
        return _resolve_name(dotted)
    raise _NotALiteral()


def _is_dict_call(node):
    """True for ``dict(a=1, b=2)``: keyword arguments only, the one call we accept (it builds a literal)."""
    return (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict"
            and not node.args and all(keyword.arg is not None for keyword in node.keywords))


def _looks_like_code(tree):
    """True if the expression contains a call (other than ``dict(k=v)``) or a lambda."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Lambda) or (isinstance(node, ast.Call) and not _is_dict_call(node)):
            return True
    return False


def safe_eval(text):
    """Parse one command-line value.

    Args:
        text (str): the value as typed, e.g. ``'0.1'``, ``'[32,32]'``, ``'torch.nn.ReLU'``, ``'CartPole-v1'``.

    Returns:
        The Python value: a literal (int, float, str, list, tuple, dict, set, bool, None), a torch.nn
        activation class, or ``text`` itself when it is neither.

    Raises:
        UserError: for text that would run code (a call or a lambda), and for torch/TensorFlow names that
            are not torch.nn activation classes (``torch.relu``, ``tf.nn.tanh``): the message names the class
            to use instead.
    """
    if not isinstance(text, str):
        raise TypeError("safe_eval expects a string, got %s" % type(text).__name__)
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        return text  # not Python at all, e.g. "ALE/Pong-v5 " or "[32, 32" - just text
    if _looks_like_code(tree):
        raise UserError("the value %r looks like code; command-line values are never run, so give a literal "
                        "(a number, string, list or dict) or a torch.nn activation class such as "
                        "torch.nn.ReLU (without brackets)" % text)
    try:
        return _evaluate(tree.body)
    except (_NotALiteral, RecursionError):
        return text
