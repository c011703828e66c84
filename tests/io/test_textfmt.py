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


def test_digit_groups_carries_and_signs_match_printf() -> None:
    # whole parts across the four-digit groups, roundings that carry into them, and
    # negatives that print as zero, mixed in one chunk (no ties: those round to even here)
    big = [9999.99996, -9999.99996, 10000.0, 99_999_999.0, -123_456_789.00004, 1e8]
    v = np.array([*big, 0.0, -0.00004, -0.0, 6e-5, 12.34567, -7.0, 1234.5, 1e10 + 0.25])
    lines = format_csv(["a"], [(v, 4)]).decode().split()[1:]
    printf = [f"{x:.4f}" for x in v]
    assert lines == [s[1:] if s.startswith("-") and float(s) == 0 else s for s in printf]


@settings(max_examples=100, deadline=None)
@given(values, values, st.integers(0, 8), st.integers(0, 8))
def test_columns_side_by_side_are_their_own_columns(
    a: np.ndarray, b: np.ndarray, da: int, db: int
) -> None:
    n = min(a.size, b.size)
    both = format_csv(["a", "b"], [(a[:n], da), (b[:n], db)]).decode().split("\n")[1:-1]
    left = format_csv(["a"], [(a[:n], da)]).decode().split("\n")[1:-1]
    right = format_csv(["b"], [(b[:n], db)]).decode().split("\n")[1:-1]
    assert both == [f"{x},{y}" for x, y in zip(left, right, strict=True)]
