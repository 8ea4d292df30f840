import numpy as np
import pytest

from ilcbase.errors import ConfigError
from ilcbase.lti import freqresp
from robust.tfparse import parse_tf

W = np.logspace(-2, 3, 41)


@pytest.mark.parametrize(
    "text, num, den",
    [
        ("(0.01s+0.5)/(0.005s+1)", [0.01, 0.5], [0.005, 1.0]),  # thesis W2, eq. (5.10)
        ("1/(0.09 s + 1)", [1.0], [0.09, 1.0]),                 # thesis W1, sec. 5.5
        ("4/(0.1s+1)", [4.0], [0.1, 1.0]),
        ("1", [1.0], [1.0]),
        ("s^2 + 2*s + 1", [1.0, 2.0, 1.0], [1.0]),
        ("(s+1)**2", [1.0, 2.0, 1.0], [1.0]),
        ("(s+1)(s+2)/(s(s+3))", [1.0, 3.0, 2.0], [1.0, 3.0, 0.0]),
        ("-s^-1", [-1.0], [1.0, 0.0]),
        ("2e-3s + 1E+1", [0.002, 10.0], [1.0]),
        ("10/(s+10)", [10.0], [1.0, 10.0]),
    ],
)
def test_parse_tf_coefficients(text, num, den):
    g = parse_tf(text)
    np.testing.assert_allclose(g.num[0][0], num, rtol=1e-15)
    np.testing.assert_allclose(g.den[0][0], den, rtol=1e-15)


def test_parse_tf_frequency_response_of_nested_expression():
    g = parse_tf("2 (s + 1) / (s^2 + 0.4 s + 4) - 1/(s+3) * (s - 1)")
    s = 1j * W
    expected = 2 * (s + 1) / (s**2 + 0.4 * s + 4) - (s - 1) / (s + 3)
    np.testing.assert_allclose(freqresp(g, W)[:, 0, 0], expected, rtol=1e-12)


def test_parse_tf_discrete_uses_z():
    g = parse_tf("0.2(z - 0.9)/(z - 0.5)", dt=0.004)
    assert g.dt == 0.004
    np.testing.assert_allclose(g.den[0][0], [1.0, -0.5])
    with pytest.raises(ConfigError, match=r"column 1: variable 's' but the system is in 'z'"):
        parse_tf("s + 1", dt=0.004)
    with pytest.raises(ConfigError, match="'dt' must be 0"):
        parse_tf("s", dt=-1.0)


@pytest.mark.parametrize(
    "text, column, message",
    [
        ("(0.01s+0.5)/(0.005s+1", 22, r"expected '\)' to close the '\(' of column 13"),
        ("s+x", 3, r"unexpected character 'x'"),
        ("2 3", 3, r"number '3' directly after a factor"),
        ("s^1.5", 3, r"exponent must be an integer, got '1.5'"),
        ("", 1, r"empty expression"),
        ("1/0", 2, r"division by zero"),
        ("s+", 3, r"expected a number, .s. or .\(., found the end"),
        ("s)", 2, r"unexpected '\)'"),
        ("z+1", 1, r"variable 'z' but the system is in 's'"),
    ],
)
def test_parse_tf_errors_point_at_the_bad_character(text, column, message):
    with pytest.raises(ConfigError, match=rf"column {column}: {message}") as info:
        parse_tf(text, name="--w2")
    lines = str(info.value).splitlines()
    assert lines[0].startswith("--w2 ")
    assert lines[2].index("^") == 2 + column - 1  # caret under the offending character
