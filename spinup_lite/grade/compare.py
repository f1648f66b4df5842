"""Comparing what a submission returned with the reference, and saying how they differ.

Every function here returns ``(passed, message)``. Messages say what was expected and what came back: the
type, shape and dtype, the largest error and *where* it is (which batch element), and, when the wrong values
match a known mistake, which mistake that is.
"""
import numpy as np


def fmt_shape(shape):
    return "[" + ", ".join(str(int(n)) for n in shape) + "]"


def _where(index, shape, element_name):
    if len(shape) == 1:
        return "%s %d" % (element_name, index[0])
    if len(shape) == 0:
        return "the value"
    return "element %s" % (tuple(int(i) for i in index),)


def close(got, expected, atol, rtol):
    """True where ``got`` is within ``atol + rtol * |expected|`` of ``expected`` (same shapes required)."""
    got, expected = np.asarray(got, dtype=np.float64), np.asarray(expected, dtype=np.float64)
    return got.shape == expected.shape and bool(np.all(np.abs(got - expected) <= atol + rtol * np.abs(expected)))


def check_values(meta, values, expected, what, *, atol=1e-4, rtol=1e-4, dtype="torch.float32",
                 element_name="batch element", shape_hint=None, mistakes=(), expect_type="torch.Tensor",
                 slack=None, slack_text=""):
    """Compare one returned tensor with the reference.

    Args:
        meta (dict or None): :func:`spinup_lite.grade.probes.describe` of the returned value.
        values (np.ndarray or None): its values (float64).
        expected (np.ndarray): the reference values; their shape is the expected shape.
        what (str): what the value is, for messages, e.g. ``"the log-likelihoods"``.
        atol, rtol (float): allowed error ``atol + rtol * |expected|`` per element.
        dtype (str or None): the required dtype (None: any floating dtype).
        element_name (str): what one index along a 1-D result is called.
        shape_hint (callable or None): ``shape_hint(got_shape) -> str or None``, advice for a wrong shape.
        mistakes (sequence of (str, np.ndarray)): known wrong answers; when the returned values match one,
            the message names it ("This is what you get if you ...").
        expect_type (str): ``"torch.Tensor"`` or ``"numpy.ndarray"``.
        slack (np.ndarray or None): a further allowed error per element, on top of ``atol + rtol * |expected|``
            (e.g. what a legitimate stabilising epsilon changes), described by ``slack_text`` in messages.

    Returns:
        ``(passed, message)``
    """
    expected = np.asarray(expected, dtype=np.float64)
    if meta is None:
        return False, "%s: nothing came back" % what
    if meta["type"] != expect_type:
        return False, "%s: expected a %s of shape %s, got a %s" % (what, expect_type, fmt_shape(expected.shape),
                                                                   meta["type"])
    got_shape = tuple(meta["shape"])
    if got_shape != expected.shape:
        message = "%s: expected shape %s, got shape %s" % (what, fmt_shape(expected.shape), fmt_shape(got_shape))
        hint = shape_hint(got_shape) if shape_hint else None
        return False, message + ("\n" + hint if hint else "")
    if dtype is not None and meta["dtype"] != dtype:
        return False, "%s: expected dtype %s, got %s" % (what, dtype, meta["dtype"])
    if values is None:
        return False, "%s: the values could not be read as numbers" % what
    if not np.all(np.isfinite(values)):
        bad = np.unravel_index(int(np.argmax(~np.isfinite(values))), values.shape) if values.ndim else ()
        return False, "%s: got a non-finite value (%s) at %s; expected %.6g" % (
            what, values[bad], _where(bad, values.shape, element_name), expected[bad])

    error = np.abs(values - expected)
    allowed = atol + rtol * np.abs(expected)
    rule = "%g + %g*|expected|" % (atol, rtol)
    if slack is not None:
        allowed = allowed + np.broadcast_to(np.asarray(slack, dtype=np.float64), allowed.shape)
        rule += " + " + slack_text
    worst_error = float(error.max()) if error.size else 0.0
    if np.all(error <= allowed):
        return True, "%s: shape %s, max abs error %.2g (allowed %s)" % (what, fmt_shape(got_shape), worst_error, rule)
    worst = np.unravel_index(int(np.argmax(error - allowed)), error.shape) if error.ndim else ()
    n_wrong = int(np.sum(error > allowed))
    message = ("%s: %d of %d values are wrong; the worst is %s: expected %.6g, got %.6g (abs error %.3g, "
               "allowed %.3g there: %s)") % (
        what, n_wrong, error.size, _where(worst, error.shape, element_name), expected[worst], values[worst],
        error[worst], allowed[worst], rule)
    for description, candidate in mistakes:
        if close(values, candidate, 10 * atol, 10 * rtol):
            message += "\nThis is what you get if you " + description + "."
            break
    return False, message


def check_gradient(values, expected, what, *, atol=1e-4, rtol=1e-3, missing_hint=""):
    """Compare a gradient (flattened) with the reference; say clearly when none arrived at all."""
    expected = np.asarray(expected, dtype=np.float64)
    expected_norm = float(np.linalg.norm(expected))
    if values is None or not np.any(values):
        if expected_norm == 0.0:
            return True, "no gradient reaches %s, as expected" % what
        return False, "no gradient reached %s (expected a gradient of norm %.3g)%s" % (
            what, expected_norm, ("; " + missing_hint) if missing_hint else "")
    if expected_norm == 0.0:
        return False, "a gradient of norm %.3g reached %s, which this loss must not train" % (
            float(np.linalg.norm(values)), what)
    if values.shape != expected.shape:
        return False, "gradient of %s: expected %d numbers, got %d" % (what, expected.size, values.size)
    error = np.abs(values - expected)
    scale = atol + rtol * np.abs(expected).max()
    if np.all(error <= scale):
        return True, "gradient of %s matches (max abs error %.2g)" % (what, float(error.max()))
    return False, "gradient of %s differs from the reference: norm %.4g instead of %.4g, max abs error %.3g" % (
        what, float(np.linalg.norm(values)), expected_norm, float(error.max()))


def check_against_variants(meta, values, variants, what, *, atol, rtol, shape_hint=None):
    """:func:`check_values` against ``variants["reference"]``; each other entry of ``variants`` (the value a
    likely mistake gives, keyed by the text that names it) that differs from the reference is offered as a
    diagnosis when the answer matches it."""
    variants = dict(variants)
    expected = variants.pop("reference")
    mistakes = [(text, value) for text, value in variants.items() if not close(value, expected, atol, rtol)]
    return check_values(meta, values, expected, what, atol=atol, rtol=rtol, shape_hint=shape_hint,
                        mistakes=mistakes)


def without_gradient(result, meta, failure):
    """A passed value check ``result`` (``(passed, message)``) passes only if the checked tensor, described by
    ``meta``, carries no gradient; ``failure`` is the message otherwise."""
    passed, message = result
    if not passed:
        return result
    if meta.get("requires_grad"):
        return False, failure
    return True, message + "\nand it carries no gradient"


def combine(*parts):
    """Combine ``(passed, message)`` pairs: passed if all passed, messages one per line."""
    return all(p for p, _ in parts), "\n".join(m for _, m in parts)
