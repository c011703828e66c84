from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hallsnap.io.textfmt import format_csv

values = arrays(
    np.float64,
    st.integers(1, 40),
    elements=st.floats(-1e7, 1e7, allow_nan=False, allow_subnormal=False),
)


@settings(max_examples=200, deadline=None)
@given(values, st.integers(0, 6))
def test_formatting_parses_back_to_the_rounded_value(v: np.ndarray, decimals: int) -> None:
    text = format_csv(["v"], [(v, decimals)]).decode().split("\n")
    assert text[0] == "v"
    assert text[-1] == ""
    back = np.array([float(s) for s in text[1:-1]])
    np.testing.assert_allclose(back, v, atol=0.5001 * 10.0**-decimals, rtol=1e-12)
    assert all("e" not in s and " " not in s for s in text[1:-1])


def test_the_text_is_printf_fixed_point_without_negative_zero() -> None:
    v = np.array([0.0, 1.5, -2.25, 10.0, 99.9996, -0.00004, 123456.789])
    lines = format_csv(["a"], [(v, 4)]).decode().split()[1:]
    assert lines == ["0.0000", "1.5000", "-2.2500", "10.0000", "99.9996", "0.0000", "123456.7890"]


def test_huge_values_fall_back_to_printf() -> None:
    v = np.array([1e300, -2.5])
    assert format_csv(["a"], [(v, 1)]).decode().split()[1:] == [f"{1e300:.1f}", "-2.5"]


def test_epoch_times_keep_their_microseconds() -> None:
    v = np.array([1_702_345_678.000001, 1_702_345_678.999999, 1_702_345_679.5])
    lines = format_csv(["t"], [(v, 6)]).decode().split()[1:]
    assert lines == [f"{x:.6f}" for x in v]
