"""neighbench's Python module against lists written here in plain NumPy: correct f64 lists
pass, a dropped pair fails naming it, f32 lists pass only within the f32 band, the finders'
lists match a brute-force search, and bad input raises ValueError naming the argument."""

import numpy as np
import pytest

import neighbench


def brute_pairs(points, radius):
    """Every ordered pair (i, j), i != j, with |p_i - p_j|^2 <= h^2 in float64."""
    difference = points[:, None, :] - points[None, :, :]
    within = (difference**2).sum(axis=2) <= radius * radius
    np.fill_diagonal(within, False)
    i, j = np.nonzero(within)
    return np.stack([i, j], axis=1)


def csr(pairs, particles):
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    pairs = pairs[order]
    offsets = np.zeros(particles + 1, dtype=np.int64)
    np.add.at(offsets, pairs[:, 0] + 1, 1)
    return np.cumsum(offsets), pairs[:, 1]


@pytest.fixture
def cloud():
    points = np.random.default_rng(7).random((2000, 3))
    return points, 0.06


def test_correct_lists_pass_as_pairs_unordered_pairs_and_csr(cloud):
    points, radius = cloud
    pairs = brute_pairs(points, radius)
    result = neighbench.verify(points, radius, pairs=pairs)
    assert result["status"] == "identical", result
    assert result["reference_pairs"] == len(pairs)
    unordered = pairs[pairs[:, 0] < pairs[:, 1]]
    assert neighbench.verify(points, radius, pairs=unordered.astype(np.uint32))["passed"]
    offsets, ids = csr(pairs, len(points))
    assert neighbench.verify(points, radius, offsets=offsets, ids=ids)["status"] == "identical"


def test_a_dropped_pair_fails_and_is_named(cloud):
    points, radius = cloud
    pairs = brute_pairs(points, radius)
    dropped = pairs[1:]
    result = neighbench.verify(points, radius, pairs=dropped)
    assert result["status"] == "different"
    assert result["missing"] == 1 and result["extra"] == 0
    first = result["first_differences"][0]
    assert first["id"] == pairs[0, 0]
    assert [n["id"] for n in first["missing"]] == [pairs[0, 1]]


def test_f32_lists_far_from_the_origin_pass_only_with_precision_f32():
    rng = np.random.default_rng(3)
    points = 100.0 + rng.random((3000, 3)) * 0.5
    radius = 0.05
    single = points.astype(np.float32)
    difference = single[:, None, :] - single[None, :, :]
    within = (difference**2).sum(axis=2, dtype=np.float32) <= np.float32(radius) ** 2
    np.fill_diagonal(within, False)
    pairs = np.stack(np.nonzero(within), axis=1)
    exact = brute_pairs(points, radius)
    if len(pairs) != len(exact) or not np.array_equal(pairs, exact):
        assert not neighbench.verify(points, radius, pairs=pairs)["passed"]
    assert neighbench.verify(points, radius, pairs=pairs, precision="f32")["passed"]


@pytest.mark.parametrize("finder", neighbench.FINDERS)
def test_find_returns_csr_lists_equal_to_a_brute_force_search(cloud, finder):
    points, radius = cloud
    offsets, ids = neighbench.find(points, radius, finder=finder)
    assert offsets.dtype == np.uint32 and len(offsets) == len(points) + 1
    found = np.stack([np.repeat(np.arange(len(points)), np.diff(offsets)), ids], axis=1)
    # The finders search the snapped points: away from h they agree with the points as given.
    assert neighbench.verify(points, radius, pairs=found)["passed"]
    assert abs(len(found) - len(brute_pairs(points, radius))) <= 2


def test_bench_times_a_finder(cloud):
    points, radius = cloud
    timing = neighbench.bench(points, radius, finder="cpu-grid", repeat=3)
    assert len(timing["samples_ms"]) == 3 and timing["median_ms"] > 0
    assert timing["pairs"] == len(neighbench.find(points, radius)[1])


def test_bad_input_raises_value_error_naming_the_argument(cloud):
    points, radius = cloud
    pairs = brute_pairs(points, radius)
    with pytest.raises(ValueError, match="points"):
        neighbench.verify(points[:, :2], radius, pairs=pairs)
    with pytest.raises(ValueError, match="precision"):
        neighbench.verify(points, radius, pairs=pairs, precision="f16")
    with pytest.raises(ValueError, match="row 0"):
        neighbench.verify(points, radius, pairs=np.array([[0, len(points)]]))
    with pytest.raises(ValueError, match="pairs"):
        neighbench.verify(points, radius, pairs=pairs.astype(float))
    with pytest.raises(ValueError, match="finder"):
        neighbench.find(points, radius, finder="gpu-grid")
    with pytest.raises(ValueError, match="radius"):
        neighbench.find(points, -1.0)
