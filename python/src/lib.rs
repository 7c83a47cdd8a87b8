//! `neighbench._native`: the Python extension behind `neighbench/__init__.py`. It takes
//! NumPy arrays through the buffer protocol (float64 points, int64 ids, C order, which the
//! Python wrapper makes them) and gives back results as JSON text (a verification, a bench)
//! or buffers of little-endian u32 (CSR lists) that the wrapper views as NumPy arrays, the
//! lists never copied.
//! Every refusal of the library (a bad shape, an id out of range, a radius too small for the
//! points) is a `ValueError` whose message names the argument or the row.

use neighbench::neighbours::{
    BruteForce, DEFAULT_LEAF_SIZE, DEFAULT_SKIN, NeighbourFinder, Octree, SearchProblem,
    SnappedSearch, UniformGrid, VerletList,
};
use neighbench::verify::{
    JudgedOn, ListShape, Precision, VerifyOptions, lists_from_csr, lists_from_pair_ids,
    verify_problem,
};
use pyo3::buffer::PyBuffer;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// A refusal of the library as the `ValueError` Python callers expect.
fn value_error(error: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(error.to_string())
}

/// The points of a float64 buffer holding `rows` rows of x, y, z.
fn points_of(py: Python<'_>, buffer: &PyBuffer<f64>) -> PyResult<Vec<[f64; 3]>> {
    let values = buffer.to_vec(py)?;
    if values.len() % 3 != 0 {
        return Err(value_error(format!(
            "points: {} values are not whole rows of x, y, z",
            values.len()
        )));
    }
    Ok(values.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect())
}

/// The finder of a name, at its defaults: those the light library has.
fn finder_named(name: &str) -> PyResult<Box<dyn NeighbourFinder>> {
    Ok(match name {
        "cpu-brute" => Box::new(BruteForce),
        "cpu-grid" => Box::new(UniformGrid::with_cells_per_radius(1)),
        // The defaults of the registry's finders (neighbench's `finders` command).
        "cpu-octree" => Box::new(Octree::new(DEFAULT_LEAF_SIZE)),
        "cpu-verlet" => Box::new(VerletList::new(DEFAULT_SKIN)),
        other if other.contains('(') => {
            return Err(value_error(format!(
                "finder: `{other}`: the module runs cpu-brute, cpu-grid, cpu-octree and cpu-verlet at the defaults `neighbench finders` lists; other parameter values are the neighbench command's"
            )));
        }
        other => {
            return Err(value_error(format!(
                "finder: `{other}` is not one of cpu-brute, cpu-grid, cpu-octree, cpu-verlet (the GPU finders are in the neighbench command)"
            )));
        }
    })
}

/// A search as Python gives it: the points, a second set, radii and a box.
struct Problem {
    points: Vec<[f64; 3]>,
    searching: usize,
    radius: f64,
    radii: Option<Vec<f64>>,
    periodic_box: Option<[f64; 3]>,
}

impl Problem {
    /// Reads and validates the arrays: `radii` covers `points` and then `against`; `radius`
    /// may be `None` only where `radii` is given.
    fn new(
        py: Python<'_>,
        points: &PyBuffer<f64>,
        radius: Option<f64>,
        against: Option<PyBuffer<f64>>,
        radii: Option<PyBuffer<f64>>,
        periodic_box: Option<[f64; 3]>,
    ) -> PyResult<Self> {
        let mut all = points_of(py, points)?;
        let searching = all.len();
        if let Some(against) = against {
            all.extend(points_of(py, &against)?);
        }
        let radii = radii.map(|r| r.to_vec(py)).transpose()?;
        let radius = match (radius, &radii) {
            (Some(radius), None) => radius,
            (None, Some(radii)) => radii.iter().copied().fold(0.0, f64::max),
            (Some(_), Some(_)) => {
                return Err(value_error(
                    "radii: give one radius or one per point (radii), not both",
                ));
            }
            (None, None) => return Err(value_error("radius: give a radius, or radii")),
        };
        let problem = Self {
            points: all,
            searching,
            radius,
            radii,
            periodic_box,
        };
        problem
            .view()
            .validate(["radius", "radii", "box", "points", "against"])
            .map_err(value_error)?;
        Ok(problem)
    }

    fn view(&self) -> SearchProblem<'_> {
        SearchProblem {
            points: &self.points,
            searching: self.searching,
            radius: self.radius,
            radii: self.radii.as_deref(),
            periodic_box: self.periodic_box,
        }
    }

    /// On neighbench's lattice, as its finders search it.
    fn snapped(&self) -> PyResult<SnappedSearch> {
        self.view().snap(|h| h, "points").map_err(value_error)
    }

    fn shape(&self) -> ListShape {
        ListShape {
            searching: self.searching,
            particles: self.points.len(),
        }
    }
}

/// The value named `given` among `choices`, or a ValueError naming the argument and every
/// choice.
fn one_of<T: Copy>(argument: &str, given: &str, choices: &[(&str, T)]) -> PyResult<T> {
    choices
        .iter()
        .find(|(name, _)| *name == given)
        .map(|&(_, value)| value)
        .ok_or_else(|| {
            let names: Vec<String> = choices
                .iter()
                .map(|(name, _)| format!("\"{name}\""))
                .collect();
            value_error(format!(
                "{argument}: must be {}, got \"{given}\"",
                names.join(" or ")
            ))
        })
}

/// u32 values that Rust computed, lent to Python through the buffer protocol as their
/// little-endian bytes, with no copy: the wrapper views them with `np.frombuffer`, and the
/// view keeps this object, and so the values, alive. A copy into a `bytes` object took a
/// quarter of `find`'s time on the splash (73 MB of lists, 70 ms, nearly all of it page
/// faults of the new object).
#[pyclass(frozen, module = "neighbench._native")]
struct LittleEndianU32 {
    values: Vec<u32>,
}

impl LittleEndianU32 {
    fn new(mut values: Vec<u32>) -> Self {
        // Nothing to do on a little-endian machine; a big-endian one swaps each value.
        for value in &mut values {
            *value = value.to_le();
        }
        Self { values }
    }
}

#[pymethods]
impl LittleEndianU32 {
    /// A read-only view of the values' bytes (`PyBuffer_FillInfo` takes a reference to this
    /// object for the view's life and refuses a writable request).
    unsafe fn __getbuffer__(
        slf: Bound<'_, Self>,
        view: *mut pyo3::ffi::Py_buffer,
        flags: std::ffi::c_int,
    ) -> PyResult<()> {
        let values = &slf.get().values;
        // SAFETY: `view` is the caller's buffer to fill; the values live as long as this
        // object, which the view holds, and a frozen class never changes them.
        let filled = unsafe {
            pyo3::ffi::PyBuffer_FillInfo(
                view,
                slf.as_ptr(),
                values.as_ptr() as *mut std::ffi::c_void,
                (4 * values.len()) as pyo3::ffi::Py_ssize_t,
                1,
                flags,
            )
        };
        if filled == 0 {
            Ok(())
        } else {
            Err(PyErr::fetch(slf.py()))
        }
    }
}

/// `verify(points, radius, pairs | (offsets, ids), precision, points_as, against, radii, box)`:
/// the verification as JSON.
#[pyfunction]
#[pyo3(signature = (points, radius, pairs=None, offsets=None, ids=None, precision="f64", points_as="given", against=None, radii=None, periodic_box=None))]
#[allow(clippy::too_many_arguments)]
fn verify(
    py: Python<'_>,
    points: PyBuffer<f64>,
    radius: Option<f64>,
    pairs: Option<PyBuffer<i64>>,
    offsets: Option<PyBuffer<i64>>,
    ids: Option<PyBuffer<i64>>,
    precision: &str,
    points_as: &str,
    against: Option<PyBuffer<f64>>,
    radii: Option<PyBuffer<f64>>,
    periodic_box: Option<[f64; 3]>,
) -> PyResult<String> {
    let problem = Problem::new(py, &points, radius, against, radii, periodic_box)?;
    let judged_on = one_of(
        "points_as",
        points_as,
        &[("given", JudgedOn::Given), ("snapped", JudgedOn::Snapped)],
    )?;
    let precision = one_of(
        "precision",
        precision,
        &[("f32", Precision::F32), ("f64", Precision::F64)],
    )?;
    let candidate = match (pairs, offsets, ids) {
        (Some(pairs), None, None) => {
            let read = lists_from_pair_ids(&pairs.to_vec(py)?, problem.shape(), "pairs")
                .map_err(value_error)?;
            (read.lists, read.listed_self)
        }
        (None, Some(offsets), Some(ids)) => {
            let widen = |values: Vec<i64>, name: &str| -> PyResult<Vec<u64>> {
                values
                    .into_iter()
                    .enumerate()
                    .map(|(k, v)| {
                        u64::try_from(v)
                            .map_err(|_| value_error(format!("{name}[{k}]: {v} is negative")))
                    })
                    .collect()
            };
            let offsets = widen(offsets.to_vec(py)?, "offsets")?;
            let ids = widen(ids.to_vec(py)?, "ids")?;
            lists_from_csr(&offsets, &ids, problem.shape(), "lists").map_err(value_error)?
        }
        _ => {
            return Err(value_error(
                "pairs: give either pairs (an (M, 2) array of ids) or both offsets and ids (CSR)",
            ));
        }
    };
    let options = VerifyOptions {
        judged_on,
        precision,
        reference: None,
    };
    let (candidate, listed_self) = candidate;
    let verification = py
        .detach(|| verify_problem(&problem.view(), &candidate, options))
        .map_err(value_error)?;
    let mut result = serde_json::to_value(&verification).map_err(value_error)?;
    result["listed_self"] = listed_self.into();
    serde_json::to_string(&result).map_err(value_error)
}

/// `find(points, radius, finder, against, radii, box)`: the finder's CSR lists on the snapped
/// points, as two objects whose buffers are the offsets' and the ids' little-endian bytes.
#[pyfunction]
#[pyo3(signature = (points, radius, finder="cpu-grid", against=None, radii=None, periodic_box=None))]
fn find(
    py: Python<'_>,
    points: PyBuffer<f64>,
    radius: Option<f64>,
    finder: &str,
    against: Option<PyBuffer<f64>>,
    radii: Option<PyBuffer<f64>>,
    periodic_box: Option<[f64; 3]>,
) -> PyResult<(LittleEndianU32, LittleEndianU32)> {
    let problem = Problem::new(py, &points, radius, against, radii, periodic_box)?;
    let mut finder = finder_named(finder)?;
    let snapped = problem.snapped()?;
    let lists = py
        .detach(|| {
            let input = snapped.input();
            neighbench::neighbours::refuse_too_many_pairs(&input, "radius")?;
            finder.find(&input)
        })
        .map_err(value_error)?;
    Ok((
        LittleEndianU32::new(lists.offsets),
        LittleEndianU32::new(lists.ids),
    ))
}

/// `bench(points, radius, finder, repeat)`: one untimed call, then `repeat` timed ones, as
/// JSON: the entry `neighbench bench --report` writes for the finder (`median_ms`, `min_ms`,
/// `max_ms`, `samples_ms`, `pairs`, `phases`...), its `name` as `finder`, with `particles` and
/// `radius`.
#[pyfunction]
#[pyo3(name = "bench", signature = (points, radius, finder="cpu-grid", repeat=11))]
fn bench_finder(
    py: Python<'_>,
    points: PyBuffer<f64>,
    radius: f64,
    finder: &str,
    repeat: usize,
) -> PyResult<String> {
    if repeat == 0 {
        return Err(value_error("repeat: must be at least 1"));
    }
    let problem = Problem::new(py, &points, Some(radius), None, None, None)?;
    let name = finder.to_string();
    let mut finder = finder_named(finder)?;
    let snapped = problem.snapped()?;
    let timed = py
        .detach(
            || -> Result<neighbench::timing::FinderTiming, neighbench::Error> {
                let input = snapped.input();
                neighbench::neighbours::refuse_too_many_pairs(&input, "radius")?;
                let sampling = neighbench::timing::Sampling::calls(repeat);
                neighbench::timing::time_one(&name, finder.as_mut(), &input, sampling)
            },
        )
        .map_err(value_error)?;
    // The CLI report's entry for the finder, named `finder`, with the search it timed.
    let mut timing = serde_json::to_value(&timed).map_err(value_error)?;
    let entry = timing
        .as_object_mut()
        .expect("a finder's timing is an object");
    entry.remove("name");
    entry.insert("finder".into(), name.into());
    entry.insert("particles".into(), problem.searching.into());
    entry.insert("radius".into(), radius.into());
    Ok(timing.to_string())
}

/// The extension module.
#[pymodule]
fn _native(module: &Bound<'_, PyModule>) -> PyResult<()> {
    module.add_function(wrap_pyfunction!(verify, module)?)?;
    module.add_function(wrap_pyfunction!(find, module)?)?;
    module.add_function(wrap_pyfunction!(bench_finder, module)?)?;
    Ok(())
}
