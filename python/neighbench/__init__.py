"""neighbench from Python: the exact checker of neighbour lists and the CPU finders.

Points are a NumPy array of shape (N, 3); ids are file order, row i being particle i.

- ``verify(points, radius, pairs=None, offsets=None, ids=None, precision="f64",
  points_as="given", lists=None)`` judges a neighbour search's lists against
  ``d**2 <= h**2`` on the points and radius as given, decided exactly. Give the lists as pairs
  (an (M, 2) array, or scipy's ``query_pairs`` set: each ordered pair once, or each unordered
  pair once), as CSR (``offsets`` of length N + 1 and ``ids``, as a scipy.sparse matrix's
  ``indptr`` and ``indices``) or as ``lists``, one sequence of ids per point (scipy's
  ``query_ball_point``). Ids are integers, or floats of whole values (as ``numpy.loadtxt``
  reads them). Lists in which every point names itself (as ``query_ball_point``'s
  do) are read without those entries, and the result's ``listed_self`` says so; where only
  some points name themselves, ValueError. Differences within the rounding band of ``precision`` (the arithmetic your search
  used) are boundary pairs, not errors. ``points_as="snapped"`` judges on the points snapped
  onto neighbench's lattice instead, with h in f32, bit for bit and with no band (one point
  set, one radius, an open box): what ``find`` searches. Returns a dict: ``status``
  ("identical", "boundary" or "different"), ``passed``, the counts, ``band``, ``computed_on``
  and the first differences with their distances.
- ``find(points, radius, finder="cpu-grid")`` returns a finder's CSR lists ``(offsets, ids)``
  as NumPy uint32 arrays, read-only views of the lists neighbench computed (never copied;
  ``.copy()`` gives a writable array). neighbench's finders search the points snapped onto its exact
  lattice of spacing ``q = 2**ceil(log2(h / 2048))`` (see its design notes), so pairs within
  about 1e-3 h of h may differ from a search on the points as given: on 1,000 random points
  in a unit cube with h = 0.1, most clouds have a few. ``verify(..., points_as="snapped")``
  judges ``find``'s lists on the points it searched.
- SPH inputs, in ``verify`` and ``find``: ``against`` (an (M, 3) array of points that are found
  and do not search, such as boundary particles; their ids follow the points' ids), ``radii``
  (one radius per point, in place of ``radius``: a pair's radius is the larger of its two) with
  ``against_radii`` for the second set, and ``box`` (a periodic box's lengths, one number for a
  cube: distances are minimum images; each length above 2h). cpu-brute and cpu-grid search
  them; the other finders raise ValueError naming what they lack.
- ``bench(points, radius, finder="cpu-grid", repeat=11)`` times a finder: a dict with
  ``median_ms``, ``min_ms``, ``max_ms``, ``samples_ms`` and ``pairs``, and the rest of the
  entry ``neighbench bench --report`` writes for it: ``phases`` (each ``name``, ``median_ms``
  and ``min_ms``) with ``phases_clock`` for cpu-grid and cpu-octree, ``counters`` for
  cpu-verlet.

Finders: cpu-brute, cpu-grid, cpu-octree, cpu-verlet. Bad input raises ValueError naming the
argument (and the row, for a bad pair).
"""

import json

import numpy as np

from . import _native

__all__ = ["verify", "find", "bench", "FINDERS"]

FINDERS = ("cpu-brute", "cpu-grid", "cpu-octree", "cpu-verlet")


def _points(points, name="points"):
    given = np.asarray(points)
    if given.dtype.kind not in "fiu":
        raise ValueError(f"{name}: must hold real coordinates, got dtype {given.dtype}")
    array = np.ascontiguousarray(given, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"{name}: must have the shape (N, 3), got {array.shape}")
    return array


def _whole_numbers(array, name):
    """Float ids (as numpy.loadtxt reads them) as int64, each a whole number below 2**53."""
    bad = ~(np.isfinite(array) & (np.floor(array) == array) & (np.abs(array) < 2.0**53))
    if bad.any():
        index = tuple(int(k) for k in np.argwhere(bad)[0])
        where = index[0] if len(index) == 1 else index
        raise ValueError(f"{name}: ids are whole numbers, got {float(array[index])!r} at {where}")
    return array.astype(np.int64)


def _ids(values, name, columns=None):
    if isinstance(values, (set, frozenset)) or (
            not hasattr(values, "__len__") and hasattr(values, "__iter__")):
        # scipy's query_pairs returns a set of pairs; a generator is as good.
        values = list(values)
    array = np.asarray(values)
    if array.size == 0 and array.dtype.kind == "f":
        # An empty Python list: no ids, whatever NumPy's default type.
        array = np.zeros((0, columns) if columns is not None else 0, np.int64)
    if array.dtype.kind == "f":
        # numpy.loadtxt reads ids as floats: whole numbers are ids, as in a CSV of pairs.
        array = _whole_numbers(array, name)
    if array.dtype.kind not in "iu":
        hint = ("; one sequence of ids per point, as scipy's query_ball_point returns, is "
                "lists=" if array.dtype.kind == "O" else "")
        raise ValueError(f"{name}: must hold integer ids, got dtype {array.dtype}{hint}")
    if columns is not None and (array.ndim != 2 or array.shape[1] != columns):
        raise ValueError(f"{name}: must have the shape (M, {columns}), got {array.shape}")
    if columns is None and array.ndim != 1:
        raise ValueError(f"{name}: must be one-dimensional, got {array.shape}")
    if array.dtype == np.uint64 and array.size and array.max() > np.iinfo(np.int64).max:
        raise ValueError(f"{name}: holds an id beyond int64")
    return np.ascontiguousarray(array, dtype=np.int64)


def _search(points, radius, against, radii, against_radii, box):
    """The arguments of a search as the native module takes them."""
    points = _points(points)
    if against is not None:
        against = _points(against, "against")
    if radius is not None:
        radius = float(radius)
    if radii is not None:
        parts = [radii] + ([] if against_radii is None else [against_radii])
        radii = np.ascontiguousarray(np.concatenate([np.ravel(r) for r in parts]), np.float64)
        if against is not None and against_radii is None:
            raise ValueError("against_radii: needed with radii and against")
    elif against_radii is not None:
        raise ValueError("against_radii: goes with radii")
    if box is not None:
        lengths = np.ravel(np.asarray(box, dtype=np.float64))
        if lengths.size == 1:
            lengths = np.repeat(lengths, 3)
        if lengths.size != 3:
            raise ValueError(f"box: give three lengths or one, got {lengths.size}")
        box = tuple(float(v) for v in lengths)
    return points, radius, against, radii, box


def _lists_as_csr(lists):
    """CSR (offsets, ids) of one sequence of neighbour ids per point."""
    rows = []
    for k, row in enumerate(lists):
        row = np.ravel(np.asarray(list(row) if isinstance(row, (set, frozenset)) else row))
        if row.size and row.dtype.kind == "f":
            row = _whole_numbers(row, f"lists[{k}]")
        if row.size and row.dtype.kind not in "iu":
            raise ValueError(f"lists[{k}]: must hold integer ids, got dtype {row.dtype}")
        rows.append(row.astype(np.int64, copy=False))
    offsets = np.zeros(len(rows) + 1, np.int64)
    np.cumsum([row.size for row in rows], out=offsets[1:])
    ids = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    return offsets, ids


def verify(points, radius=None, pairs=None, offsets=None, ids=None, precision="f64",
           points_as="given", against=None, radii=None, against_radii=None, box=None,
           lists=None):
    """Judges neighbour lists against the exact predicate; see the module's doc."""
    points, radius, against, radii, box = _search(
        points, radius, against, radii, against_radii, box)
    if lists is not None:
        if pairs is not None or offsets is not None or ids is not None:
            raise ValueError("lists: give one of lists, pairs, or offsets and ids")
        offsets, ids = _lists_as_csr(lists)
        if len(offsets) != len(points) + 1:
            raise ValueError(f"lists: holds {len(offsets) - 1} lists; the {len(points)} points "
                             "need one each")
    if pairs is not None and (offsets is not None or ids is not None):
        raise ValueError("pairs: give either pairs or offsets and ids, not both")
    if pairs is not None:
        pairs = _ids(pairs, "pairs", columns=2)
    if offsets is not None or ids is not None:
        if offsets is None or ids is None:
            raise ValueError("offsets: CSR lists need both offsets and ids")
        offsets, ids = _ids(offsets, "offsets"), _ids(ids, "ids")
    result = json.loads(
        _native.verify(points, radius, pairs, offsets, ids, str(precision), str(points_as),
                       against, radii, box)
    )
    result["passed"] = result["missing"] == 0 and result["extra"] == 0
    if result["passed"]:
        result["status"] = "identical" if result["boundary"] == 0 else "boundary"
    else:
        result["status"] = "different"
    return result


def find(points, radius=None, finder="cpu-grid", against=None, radii=None, against_radii=None,
         box=None):
    """A finder's CSR lists (offsets, ids) as uint32 arrays; see the module's doc."""
    points, radius, against, radii, box = _search(
        points, radius, against, radii, against_radii, box)
    offsets, ids = _native.find(points, radius, str(finder), against, radii, box)
    return np.frombuffer(offsets, dtype="<u4"), np.frombuffer(ids, dtype="<u4")


def bench(points, radius, finder="cpu-grid", repeat=11):
    """Times a finder on the points; see the module's doc."""
    if isinstance(repeat, bool) or not isinstance(repeat, (int, np.integer)) or repeat < 1:
        raise ValueError(f"repeat: must be a whole number of calls, at least 1, got {repeat!r}")
    return json.loads(_native.bench(_points(points), float(radius), str(finder), int(repeat)))
