import numpy as np

from hallsnap.arrays import concat_ranges


def test_concat_ranges_equals_the_loop_it_replaces() -> None:
    rng = np.random.default_rng(0)
    starts, counts = rng.integers(0, 50, 30), rng.integers(0, 4, 30)
    want = np.concatenate([np.arange(s, s + c) for s, c in zip(starts, counts, strict=True)])
    np.testing.assert_array_equal(concat_ranges(starts, counts), want)
    assert concat_ranges(np.zeros(0, np.int64), np.zeros(0, np.int64)).size == 0
