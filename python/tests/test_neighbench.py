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


def test_lists_as_scipy_writes_them_pass(cloud):
    # scipy's query_pairs returns a set of unordered pairs, query_ball_point one list per point
    # that names the point itself (as an object array), and a sparse matrix is CSR with the
    # diagonal: written here in NumPy the same way.
    points, radius = cloud
    pairs = brute_pairs(points, radius)
    as_set = {(int(i), int(j)) for i, j in pairs if i < j}
    result = neighbench.verify(points, radius, pairs=as_set)
    assert result["status"] == "identical" and not result["listed_self"], result
    ball = np.empty(len(points), dtype=object)
    for i in range(len(points)):
        ball[i] = sorted([i] + list(pairs[pairs[:, 0] == i, 1]))
    result = neighbench.verify(points, radius, lists=ball)
    assert result["status"] == "identical" and result["listed_self"], result
    with_diagonal = np.concatenate([pairs, np.stack([np.arange(len(points))] * 2, axis=1)])
    offsets, ids = csr(with_diagonal, len(points))
    result = neighbench.verify(points, radius, offsets=offsets, ids=ids)
    assert result["status"] == "identical" and result["listed_self"], result
    assert neighbench.verify(points, radius, pairs=with_diagonal)["listed_self"]
    # Lists are judged as lists: one pair less is missing, with or without the self entries.
    dropped = next(j for j in ball[5] if j != 5)
    ball[5] = [j for j in ball[5] if j != dropped]
    result = neighbench.verify(points, radius, lists=ball)
    assert result["missing"] == 1 and result["listed_self"], result
    # Only some points naming themselves is no convention: refused, naming the first.
    some = [[j for j in row if j != i] for i, row in enumerate(ball)]
    some[7].append(7)
    with pytest.raises(ValueError, match="particle 7 lists itself, as 1 of the 2000"):
        neighbench.verify(points, radius, lists=some)
    with pytest.raises(ValueError, match="holds 1999 lists; the 2000 points"):
        neighbench.verify(points, radius, lists=some[1:])
    with pytest.raises(ValueError, match="lists="):
        neighbench.verify(points, radius, pairs=ball)


def test_pairs_read_by_numpy_loadtxt_as_floats_pass(cloud, tmp_path):
    # numpy.loadtxt reads ids as float64: whole numbers are ids, anything else is refused.
    points, radius = cloud
    pairs = brute_pairs(points, radius)
    path = tmp_path / "pairs.txt"
    np.savetxt(path, pairs, fmt="%d")
    loaded = np.loadtxt(path)
    assert loaded.dtype == np.float64
    assert neighbench.verify(points, radius, pairs=loaded)["status"] == "identical"
    offsets, ids = csr(pairs, len(points))
    rows = [ids[offsets[k]:offsets[k + 1]].astype(float) for k in range(len(points))]
    assert neighbench.verify(points, radius, lists=rows)["status"] == "identical"
    loaded[5, 1] = 2.5
    with pytest.raises(ValueError, match=r"pairs: ids are whole numbers, got 2.5 at \(5, 1\)"):
        neighbench.verify(points, radius, pairs=loaded)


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


def test_lists_of_a_cloud_too_wide_for_the_lattice_are_judged():
    # Clusters every 4 m along a 600 m channel: 12,000 radii, more than the finders' lattice
    # holds, so find refuses it by its extent while verify judges the lists all the same.
    rng = np.random.default_rng(11)
    points = rng.random((3000, 3)) * 0.2
    points[:, 0] += (np.arange(3000) % 150) * 4.0
    radius = 0.05
    pairs = np.concatenate([brute_pairs(points[k::150], radius) * 150 + k for k in range(150)])
    assert len(pairs) > 1000
    assert neighbench.verify(points, radius, pairs=pairs)["status"] == "identical"
    result = neighbench.verify(points, radius, pairs=pairs[1:])
    assert result["status"] == "different" and result["missing"] == 1, result
    with pytest.raises(ValueError, match="exact-lattice limit"):
        neighbench.find(points, radius)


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


def test_found_lists_are_read_only_views_that_outlive_every_other_reference(cloud):
    import gc

    points, radius = cloud
    offsets, ids = neighbench.find(points, radius)
    copies = offsets.copy(), ids.copy()
    assert not offsets.flags.writeable and not ids.flags.writeable
    with pytest.raises(ValueError):
        ids[0] = 1
    # Other searches allocate and free lists meanwhile; the views keep their own.
    for _ in range(3):
        neighbench.find(points * 0.5, radius)
    gc.collect()
    assert np.array_equal(offsets, copies[0]) and np.array_equal(ids, copies[1])
    assert offsets.dtype == np.dtype("<u4") and offsets[-1] == len(ids)


@pytest.mark.parametrize("finder", neighbench.FINDERS)
def test_find_lists_are_identical_on_the_points_it_searched(finder):
    # The README's cloud: its snapped search differs from the points as given at a few pairs
    # that the snapping moved across h, so the lists are judged on the snapped points.
    points = np.random.default_rng(0).random((1000, 3))
    radius = 0.1
    offsets, ids = neighbench.find(points, radius, finder=finder)
    given = neighbench.verify(points, radius, offsets=offsets, ids=ids)
    assert given["status"] == "different"
    assert given["smallest_passing_band"] < 1e-3 * radius
    snapped = neighbench.verify(points, radius, offsets=offsets, ids=ids, points_as="snapped")
    assert snapped["status"] == "identical", snapped
    assert snapped["band"] == 0 and snapped["computed_on"].startswith("points snapped")
    found = np.stack([np.repeat(np.arange(len(points)), np.diff(offsets)), ids], axis=1)
    dropped = neighbench.verify(points, radius, pairs=found[1:], points_as="snapped")
    assert dropped["missing"] == 1 and dropped["extra"] == 0
    assert dropped["first_differences"][0]["id"] == found[0, 0]


def test_bench_times_a_finder(cloud):
    points, radius = cloud
    timing = neighbench.bench(points, radius, finder="cpu-grid", repeat=3)
    assert len(timing["samples_ms"]) == 3 and timing["median_ms"] > 0
    assert timing["pairs"] == len(neighbench.find(points, radius)[1])
    assert timing["finder"] == "cpu-grid" and timing["particles"] == len(points)
    # Where the calls' time went, on the wall clock, as `neighbench bench` reports it: each
    # phase no longer than the slowest call, and the lowest of each adding up to no more
    # than the fastest call.
    assert timing["phases_clock"] == "wall"
    phases = timing["phases"]
    assert [phase["name"] for phase in phases] == ["bounds", "sort", "query", "lists by id"]
    assert all(0 <= phase["min_ms"] <= phase["median_ms"] <= timing["max_ms"] for phase in phases)
    assert sum(phase["min_ms"] for phase in phases) <= timing["min_ms"]
    # A finder that times no phases reports none.
    assert "phases" not in neighbench.bench(points, radius, finder="cpu-brute", repeat=1)


def test_bad_input_raises_value_error_naming_the_argument(cloud):
    points, radius = cloud
    pairs = brute_pairs(points, radius)
    with pytest.raises(ValueError, match="points"):
        neighbench.verify(points[:, :2], radius, pairs=pairs)
    with pytest.raises(ValueError, match="precision"):
        neighbench.verify(points, radius, pairs=pairs, precision="f16")
    with pytest.raises(ValueError, match="points_as"):
        neighbench.verify(points, radius, pairs=pairs, points_as="rounded")
    with pytest.raises(ValueError, match="snapped points judge one point set"):
        neighbench.verify(points, radius, pairs=pairs, points_as="snapped", box=1.0)
    with pytest.raises(ValueError, match="row 0"):
        neighbench.verify(points, radius, pairs=np.array([[0, len(points)]]))
    with pytest.raises(ValueError, match="pairs: ids are whole numbers"):
        neighbench.verify(points, radius, pairs=pairs + 0.5)
    with pytest.raises(ValueError, match="finder"):
        neighbench.find(points, radius, finder="gpu-grid")
    with pytest.raises(ValueError, match="at the defaults"):
        neighbench.find(points, radius, finder="cpu-verlet(skin=0.1)")
    with pytest.raises(ValueError, match="points: must hold real coordinates"):
        neighbench.find(points.astype(complex), radius)
    for repeat in [0, -1, 1.5, True]:
        with pytest.raises(ValueError, match="repeat"):
            neighbench.bench(points, radius, repeat=repeat)
    # A bad radius among radii is named as one, not as the radius it spoils.
    with pytest.raises(ValueError, match=r"radii: value 0: must be a positive finite number"):
        neighbench.find(points, radii=np.full(len(points), -radius))
    with pytest.raises(ValueError, match="radius"):
        neighbench.find(points, -1.0)
    # A coordinate that is not finite is named by its array and row, in both calls; a NaN
    # would otherwise have no neighbours and pass unnoticed.
    holed = points.copy()
    holed[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"points: row 3: coordinates must be finite"):
        neighbench.find(holed, radius)
    with pytest.raises(ValueError, match=r"points: row 3: coordinates must be finite"):
        neighbench.verify(holed, radius, pairs=pairs)
    with pytest.raises(ValueError, match=r"against: row 1: coordinates must be finite"):
        neighbench.find(points, radius, against=np.array([[0.0, 0, 0], [np.inf, 0, 0]]))
    with pytest.raises(ValueError, match=r"against: must have the shape \(N, 3\)"):
        neighbench.find(points, radius, against=np.zeros((2, 2)))


def sph_pairs(points, searching, radii, box=None):
    """Every ordered pair (i < searching, j != i) with the minimum image distance at most
    max(h_i, h_j), in float64: the images are the 27 shifted copies, not a rounding formula."""
    shifts = [np.zeros(3)]
    if box is not None:
        grid = np.array(np.meshgrid(*[[-1, 0, 1]] * 3)).reshape(3, -1).T
        shifts = grid * np.asarray(box)
    squared = np.full((searching, len(points)), np.inf)
    for shift in shifts:
        difference = points[None, :, :] + shift - points[:searching, None, :]
        squared = np.minimum(squared, (difference**2).sum(axis=2))
    bound = np.maximum(radii[:searching, None], radii[None, :]) ** 2
    within = squared <= bound
    within[np.arange(searching), np.arange(searching)] = False
    i, j = np.nonzero(within)
    return np.stack([i, j], axis=1)


def test_two_sets_radii_and_a_periodic_box_agree_with_numpy():
    rng = np.random.default_rng(11)
    fluid, boundary = rng.random((1200, 3)), rng.random((500, 3))
    radii = rng.uniform(0.03, 0.08, 1200)
    against_radii = rng.uniform(0.03, 0.08, 500)
    everything = np.vstack([fluid, boundary])
    all_radii = np.concatenate([radii, against_radii])
    cases = [
        (dict(radius=0.06, against=boundary), sph_pairs(everything, 1200, np.full(1700, 0.06))),
        (dict(radii=radii), sph_pairs(fluid, 1200, radii)),
        (dict(radius=0.06, box=1.0), sph_pairs(fluid, 1200, np.full(1200, 0.06), [1.0] * 3)),
        (
            dict(against=boundary, radii=radii, against_radii=against_radii, box=[1.0, 1.0, 1.0]),
            sph_pairs(everything, 1200, all_radii, [1.0] * 3),
        ),
    ]
    for arguments, pairs in cases:
        result = neighbench.verify(fluid, pairs=pairs, **arguments)
        assert result["status"] == "identical", (arguments.keys(), result)
        dropped = neighbench.verify(fluid, pairs=pairs[1:], **arguments)
        assert dropped["missing"] == 1, arguments.keys()
        assert dropped["first_differences"][0]["id"] == pairs[0, 0]
        offsets, ids = neighbench.find(fluid, finder="cpu-grid", **arguments)
        assert len(offsets) == 1201
        # cpu-grid searches the snapped points: it differs only at pairs the snapping moved
        # across their radius, a few at most.
        found = neighbench.verify(fluid, offsets=offsets, ids=ids, **arguments)
        assert found["missing"] + found["extra"] <= 3, (arguments.keys(), found)
    with pytest.raises(ValueError, match="cpu-octree"):
        neighbench.find(fluid, 0.06, finder="cpu-octree", box=1.0)
    with pytest.raises(ValueError, match="box"):
        neighbench.verify(fluid, 0.6, pairs=cases[0][1], box=1.0)
    with pytest.raises(ValueError, match="against_radii"):
        neighbench.verify(fluid, pairs=cases[0][1], against=boundary, radii=radii)
