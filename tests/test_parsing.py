"""Numbers typed by a user, and limits printed with their exact figures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elregion.exceptions import ConfigError
from elregion.parsing import exact, finite_number, parse_number


@pytest.mark.parametrize("value, text", [
    (10_000_000, "10000000"), (1e7, "10000000"), (1_000_000.0, "1000000"), (0.001, "0.001"),
    (10000.001 / 0.001, "10000001"), (10000000.5, "10000000.5"), (2.5e-9, "2.5e-09"),
    (-3.0, "-3"), (math.inf, "inf"), (1e300, "1e+300"),
])
def test_exact_prints_the_figure(value, text) -> None:
    assert exact(value) == text


def test_bounds_are_printed_in_full() -> None:
    with pytest.raises(ConfigError) as e:
        parse_number("2000000", "--steps", integer=True, maximum=1_000_000)
    assert str(e.value) == "--steps: expected a number <= 1000000, got '2000000'"
    with pytest.raises(ConfigError, match="expected a number >= 0.001, got '0'"):
        parse_number("0", "--duration", minimum=0.001)


@pytest.mark.parametrize("value, expected", [
    (1, 1.0), (0.5, 0.5), ("2e-3", 0.002), (np.float32(1.5), 1.5),
    (None, None), (True, None), (False, None), ("x", None), ([], None),
    (float("nan"), None), (float("inf"), None), ("-inf", None),
])
def test_a_stored_metric_is_a_finite_number_or_none(value, expected) -> None:
    assert finite_number(value) == expected
