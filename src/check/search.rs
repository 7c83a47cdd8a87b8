//! The search that `check --points` and `bench` run, read from its files: the points, and
//! optionally a second set searched against (`--against`, such as boundary particles), radii
//! per point (`--radii`, `--against-radii`) and a periodic box (`--box`). It becomes a
//! [`SearchProblem`] for the exact oracle and, snapped onto the lattice, a
//! [`SnappedSearch`] whose input the finders search.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::InputError;
use crate::neighbours::{SearchProblem, SnappedSearch};

/// The files and values of a points search, as the command line gives them.
#[derive(Debug, Clone, Copy)]
pub struct PointsFiles<'a> {
    /// `--points`: the points that search.
    pub points: &'a Path,
    /// `--radius`: one radius for every point; `None` where `radii` gives them.
    pub radius: Option<f64>,
    /// `--against`: points that are found and do not search.
    pub against: Option<&'a Path>,
    /// `--radii`: a radius for each point of `points`.
    pub radii: Option<&'a Path>,
    /// `--against-radii`: a radius for each point of `against`.
    pub against_radii: Option<&'a Path>,
    /// `--box`: a periodic box's lengths.
    pub periodic_box: Option<[f64; 3]>,
}

impl<'a> PointsFiles<'a> {
    /// One points file with one radius.
    pub fn single(points: &'a Path, radius: f64) -> Self {
        Self {
            points,
            radius: Some(radius),
            against: None,
            radii: None,
            against_radii: None,
            periodic_box: None,
        }
    }

    /// The files read, with the flag each came from, for provenance.
    pub fn inputs(&self) -> Vec<(&'a Path, &'static str)> {
        let mut inputs = vec![(self.points, "points")];
        inputs.extend(self.against.map(|p| (p, "against")));
        inputs.extend(self.radii.map(|p| (p, "radii")));
        inputs.extend(self.against_radii.map(|p| (p, "against radii")));
        inputs
    }
}

/// What a report records of a search beyond one point set with one radius in an open box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct SearchExtensions {
    /// The second set's file, whose points are found and do not search.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub against: Option<String>,
    /// Its points; their ids follow the searching points'.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub against_points: usize,
    /// The smallest per-particle radius, where each point has its own (the report's radius
    /// is then the largest; a pair's radius is the larger of its two).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub smallest_radius: Option<f64>,
    /// The periodic box's lengths (distances are minimum images).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub periodic_box: Option<[f64; 3]>,
}

impl SearchExtensions {
    /// What a table's header adds after the points: `", against 1000 points of b.npy, radii
    /// from 0.03, periodic box 1 x 1 x 1"`; empty for `None`.
    pub fn describe(extensions: Option<&Self>) -> String {
        let Some(extensions) = extensions else {
            return String::new();
        };
        let mut text = String::new();
        if let Some(against) = &extensions.against {
            text.push_str(&format!(
                ", against {} points of {against}",
                extensions.against_points
            ));
        }
        if let Some(smallest) = extensions.smallest_radius {
            text.push_str(&format!(", per-particle radii from {smallest}"));
        }
        if let Some(l) = extensions.periodic_box {
            text.push_str(&format!(", periodic box {} x {} x {}", l[0], l[1], l[2]));
        }
        text
    }
}

fn is_zero(value: &usize) -> bool {
    *value == 0
}

/// A points search as read: every point (the searching ones first) and its radii.
#[derive(Debug, Clone)]
pub struct LoadedSearch {
    /// Every point, the searching set first.
    pub points: Vec<[f64; 3]>,
    /// How many points search.
    pub searching: usize,
    /// One radius, or the largest.
    pub radius: f64,
    /// Each point's radius, where given.
    pub radii: Option<Vec<f64>>,
    /// The periodic box.
    pub periodic_box: Option<[f64; 3]>,
    /// The second set's file.
    against: Option<String>,
    /// Each point's atom id, where every point file names its points by id (LAMMPS dumps
    /// with an `id` column): how lists that name atoms are mapped onto points.
    pub atom_ids: Option<Vec<u64>>,
    /// The periodic box the points' file says they lie in (a LAMMPS dump's `pp pp pp`), which
    /// `--box` may not have given.
    pub file_box: Option<[f64; 3]>,
}

impl LoadedSearch {
    /// Reads and checks the search of `files`; an error names the flag.
    pub fn load(files: &PointsFiles) -> Result<Self, InputError> {
        let crate::points::PointsWithIds {
            mut points,
            mut atom_ids,
            periodic_box: file_box,
        } = crate::points::read_points_and_ids(files.points)?;
        let searching = points.len();
        if let Some(against) = files.against {
            let against = crate::points::read_points_and_ids(against)?;
            points.extend(against.points);
            atom_ids = match (atom_ids, against.atom_ids) {
                (Some(mut ids), Some(against_ids)) => {
                    ids.extend(against_ids);
                    Some(ids)
                }
                _ => None,
            };
        }
        // Ids that name a point of each set map no pair onto one point: as if there were none
        // (two dumps of separate runs, each from 1; a search without LAMMPS pairs is unharmed).
        if atom_ids
            .as_deref()
            .is_some_and(|ids| shares_atom_ids(ids, searching))
        {
            atom_ids = None;
        }
        let radii = match (files.radius, files.radii) {
            (Some(_), Some(_)) => {
                return Err(InputError::new(
                    "--radii",
                    "",
                    "give one radius with --radius or one per point with --radii, not both",
                ));
            }
            (None, None) => {
                return Err(InputError::new(
                    "--radius",
                    "",
                    "give the support radius, or --radii FILE with one per point",
                ));
            }
            (Some(_), None) => {
                if files.against_radii.is_some() {
                    return Err(InputError::new(
                        "--against-radii",
                        "",
                        "goes with --radii: with --radius every point has the same radius",
                    ));
                }
                None
            }
            (None, Some(path)) => Some(read_all_radii(files, path, searching, points.len())?),
        };
        let radius = match (&radii, files.radius) {
            (Some(radii), _) => radii.iter().copied().fold(0.0, f64::max),
            (None, Some(radius)) => radius,
            (None, None) => unreachable!("refused above"),
        };
        let search = Self {
            points,
            searching,
            radius,
            radii,
            periodic_box: files.periodic_box,
            against: files.against.map(|p| p.display().to_string()),
            atom_ids,
            file_box,
        };
        let points_flag = if files.against.is_some() {
            "--points and --against"
        } else {
            "--points"
        };
        search
            .problem()
            .validate(["--radius", "--radii", "--box", points_flag, "--against"])?;
        Ok(search)
    }

    /// The shape of its lists: a row for each searching point, ids over every point.
    pub fn list_shape(&self) -> crate::verify::ListShape {
        crate::verify::ListShape {
            searching: self.searching,
            particles: self.points.len(),
        }
    }

    /// The problem the oracle decides.
    pub fn problem(&self) -> SearchProblem<'_> {
        SearchProblem {
            points: &self.points,
            searching: self.searching,
            radius: self.radius,
            radii: self.radii.as_deref(),
            periodic_box: self.periodic_box,
        }
    }

    /// The search snapped onto the lattice of its largest radius, as the finders search it (an
    /// extent too wide for the lattice is blamed on the radius).
    pub fn snapped(&self, source: &str) -> Result<SnappedSearch, InputError> {
        self.problem().snap(|h| h, source).map_err(|e| {
            if e.source == "radius" {
                InputError::new("--radius", "", e.message)
            } else {
                e
            }
        })
    }

    /// What a report records of the extensions; `None` for a plain search.
    pub fn extensions(&self) -> Option<SearchExtensions> {
        if self.problem().is_plain() {
            return None;
        }
        Some(SearchExtensions {
            against: self.against.clone(),
            against_points: self.points.len() - self.searching,
            smallest_radius: self
                .radii
                .as_ref()
                .map(|radii| radii.iter().copied().fold(f64::INFINITY, f64::min)),
            periodic_box: self.periodic_box,
        })
    }
}

/// Whether an atom id names a point of the first `searching` and one of the rest alike: each
/// set's ids are distinct already (its reader checks) and ascending, so a merge-like walk finds
/// a shared one.
fn shares_atom_ids(ids: &[u64], searching: usize) -> bool {
    let (first, second) = ids.split_at(searching.min(ids.len()));
    let (mut a, mut b) = (0, 0);
    while a < first.len() && b < second.len() {
        match first[a].cmp(&second[b]) {
            std::cmp::Ordering::Less => a += 1,
            std::cmp::Ordering::Greater => b += 1,
            std::cmp::Ordering::Equal => return true,
        }
    }
    false
}

/// The radii of every point: `--radii` for the searching ones, `--against-radii` for the
/// second set (required with `--against`).
fn read_all_radii(
    files: &PointsFiles,
    path: &Path,
    searching: usize,
    particles: usize,
) -> Result<Vec<f64>, InputError> {
    let mut radii = crate::points::read_radii(path)?;
    if radii.len() != searching {
        return Err(InputError::new(
            "--radii",
            "",
            format!(
                "holds {} radii for the {searching} points of --points",
                radii.len()
            ),
        ));
    }
    match (files.against, files.against_radii) {
        (Some(_), None) => {
            return Err(InputError::new(
                "--against-radii",
                "",
                "is needed with --radii and --against: a radius for each point of --against",
            ));
        }
        (None, Some(_)) => {
            return Err(InputError::new(
                "--against-radii",
                "",
                "goes with --against",
            ));
        }
        (Some(_), Some(against_path)) => {
            let against = crate::points::read_radii(against_path)?;
            if against.len() != particles - searching {
                return Err(InputError::new(
                    "--against-radii",
                    "",
                    format!(
                        "holds {} radii for the {} points of --against",
                        against.len(),
                        particles - searching
                    ),
                ));
            }
            radii.extend(against);
        }
        (None, None) => {}
    }
    Ok(radii)
}

/// Parses `--box LX,LY,LZ` (or one length for a cube).
pub fn parse_box(text: &str) -> Result<[f64; 3], InputError> {
    let values: Result<Vec<f64>, _> = text.split(',').map(|v| v.trim().parse::<f64>()).collect();
    let refuse = |message: String| InputError::new("--box", "", message);
    match values.map_err(|_| refuse(format!("`{text}` is not a list of lengths")))?[..] {
        [l] => Ok([l; 3]),
        [x, y, z] => Ok([x, y, z]),
        _ => Err(refuse(format!(
            "`{text}`: give three lengths LX,LY,LZ, or one for a cube"
        ))),
    }
}
