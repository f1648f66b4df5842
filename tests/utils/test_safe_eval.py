"""Tests of the restricted evaluator used for command-line values: literals and activations, never code."""
import pytest
import torch

from spinup_lite.utils.errors import UserError
from spinup_lite.utils.safe_eval import activation_classes, activation_path, safe_eval


@pytest.mark.parametrize("text, expected", [
    ("0.1", 0.1),
    ("-3", -3),
    ("1e-3", 1e-3),
    ("[32,32]", [32, 32]),
    ("(32,)", (32,)),
    ("'quoted'", "quoted"),
    ("{'hidden_sizes': [8], 'x': None}", {"hidden_sizes": [8], "x": None}),
    ("dict(a=1, b=[2, 3])", {"a": 1, "b": [2, 3]}),
    ("True", True),
    ("False", False),
    ("None", None),
    ("{1, 2}", {1, 2}),
])
def test_literals(text, expected):
    value = safe_eval(text)
    assert value == expected and type(value) is type(expected)


@pytest.mark.parametrize("text, expected", [
    ("torch.nn.ReLU", torch.nn.ReLU),
    ("nn.Tanh", torch.nn.Tanh),
    ("torch.nn.modules.activation.ELU", torch.nn.ELU),
    ("torch.nn.Identity", torch.nn.Identity),
    ("[nn.ReLU, nn.Tanh]", [torch.nn.ReLU, torch.nn.Tanh]),
])
def test_activation_names(text, expected):
    assert safe_eval(text) == expected


@pytest.mark.parametrize("text", ["CartPole-v1", "ALE/Pong-v5", "npg", "auto", "some text", "[32, 32",
                                  "data/run_s0", "a.b.c", "x[0]"])
def test_anything_else_stays_a_string(text):
    assert safe_eval(text) == text


@pytest.mark.parametrize("text", [
    "__import__('os').system('touch {marker}')",
    "open('{marker}', 'w')",
    "[1, open('{marker}', 'w')]",
    "(lambda: open('{marker}', 'w'))",
    "dict(a=open('{marker}', 'w'))",
    "torch.nn.ReLU()",
])
def test_code_is_refused_and_never_run(text, tmp_path):
    marker = tmp_path / "was_run"
    with pytest.raises(UserError, match="looks like code"):
        safe_eval(text.format(marker=marker))
    assert not marker.exists()


def test_an_expression_hidden_in_arithmetic_is_only_text(tmp_path):
    marker = tmp_path / "was_run"
    text = "1 + [open('%s', 'w')][0]" % marker
    with pytest.raises(UserError):
        safe_eval(text)
    assert not marker.exists()


@pytest.mark.parametrize("text, suggestion", [
    ("torch.relu", "torch.nn.ReLU"),
    ("torch.tanh", "torch.nn.Tanh"),
    ("F.leaky_relu", "torch.nn.LeakyReLU"),
    ("torch.nn.functional.elu", "torch.nn.ELU"),
    ("tf.nn.relu", "torch.nn.ReLU"),
    ("tf.tanh", "torch.nn.Tanh"),
])
def test_framework_functions_get_a_suggestion(text, suggestion):
    with pytest.raises(UserError) as caught:
        safe_eval(text)
    assert suggestion in str(caught.value)
    assert text in str(caught.value)


def test_activation_path_round_trips_every_activation():
    classes = activation_classes()
    assert {"ReLU", "Tanh", "ELU", "Sigmoid", "LeakyReLU", "Identity"} <= set(classes)
    for cls in classes.values():
        path = activation_path(cls)
        assert path.startswith("torch.nn.")
        assert safe_eval(path) is cls
    assert activation_path(torch.relu) is None
    assert activation_path(torch.nn.Linear) is None  # a layer, not an activation


def test_only_strings_are_accepted():
    with pytest.raises(TypeError):
        safe_eval(3)
