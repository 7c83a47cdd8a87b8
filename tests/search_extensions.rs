//! SPH codes' inputs beyond one point set with one radius in an open box: a second point set
//! searched against (boundary particles), a radius per particle (a pair's radius the larger of
//! its two) and a periodic box (minimum images). Each case is held to a brute force written
//! here in plain f64, independently of neighbench's oracle: the lists it writes pass
//! `check --lists`, one pair dropped fails naming it, `cpu-brute` and `cpu-grid` are identical
//! on the snapped search, and finders that do not search the extensions are refused by name.
//! The periodic cases plant pairs across every face, edge and corner of the box.

mod common;

use std::path::{Path, PathBuf};

use common::{neighbench, random_points};
use neighbench::neighbours::{
    BruteForce, NeighbourFinder, NeighbourLists, SearchProblem, UniformGrid, sorted_difference,
};
use neighbench::verify::{VerifyOptions, verify_problem};

fn folder(test: &str) -> PathBuf {
    let folder = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("search-extensions")
        .join(test);
    std::fs::create_dir_all(&folder).unwrap();
    folder
}

/// The independent oracle: every ordered pair (i searching, j any other) with
/// `d <= max(h_i, h_j)`, `d` the least distance over the 27 images in a periodic box.
fn brute_force(
    points: &[[f64; 3]],
    searching: usize,
    radii: &[f64],
    periodic_box: Option<[f64; 3]>,
) -> Vec<Vec<u32>> {
    let images: Vec<[f64; 3]> = match periodic_box {
        None => vec![[0.0; 3]],
        Some(l) => (0..27)
            .map(|k| {
                let s = [k % 3, (k / 3) % 3, k / 9].map(|v| v as f64 - 1.0);
                [s[0] * l[0], s[1] * l[1], s[2] * l[2]]
            })
            .collect(),
    };
    (0..searching)
        .map(|i| {
            (0..points.len())
                .filter(|&j| j != i)
                .filter(|&j| {
                    let radius = radii[i].max(radii[j]);
                    images.iter().any(|shift| {
                        let d2: f64 = (0..3)
                            .map(|k| points[j][k] + shift[k] - points[i][k])
                            .map(|d| d * d)
                            .sum();
                        // Random coordinates: no pair lies within rounding of the radius.
                        assert!((d2.sqrt() - radius).abs() > 1e-12);
                        d2 <= radius * radius
                    })
                })
                .map(|j| j as u32)
                .collect()
        })
        .collect()
}

/// Pairs planted across every face, edge and corner of the unit box `[0, 1)³`: for each of
/// the 26 directions, a point near the face, edge or corner and one just across it.
fn across_the_box(spacing: f64) -> Vec<[f64; 3]> {
    let mut points = Vec::new();
    for k in 0..27i32 {
        let direction = [k % 3, (k / 3) % 3, k / 9].map(|v| v - 1);
        if direction == [0, 0, 0] {
            continue;
        }
        // Near the side the direction points to, and its image just inside the other side.
        let near = direction.map(|d| match d {
            1 => 1.0 - spacing * 0.3,
            -1 => spacing * 0.3,
            _ => 0.5 + 0.013 * k as f64,
        });
        let across = std::array::from_fn(|a| match direction[a] {
            1 => spacing * 0.17,
            -1 => 1.0 - spacing * 0.21,
            _ => near[a] + spacing * 0.05,
        });
        points.push(near);
        points.push(across);
    }
    points
}

fn write_points(path: &Path, points: &[[f64; 3]]) {
    let mut text = String::from("x,y,z\n");
    for p in points {
        text.push_str(&format!("{:?},{:?},{:?}\n", p[0], p[1], p[2]));
    }
    std::fs::write(path, text).unwrap();
}

fn write_radii(path: &Path, radii: &[f64]) {
    let text: String = radii.iter().map(|h| format!("{h:?}\n")).collect();
    std::fs::write(path, format!("h\n{text}")).unwrap();
}

/// Ordered pairs as CSV, leaving out `dropped`.
fn write_pairs(path: &Path, lists: &[Vec<u32>], dropped: Option<(usize, u32)>) {
    let mut text = String::from("i,j\n");
    for (i, list) in lists.iter().enumerate() {
        for &j in list {
            if dropped != Some((i, j)) {
                text.push_str(&format!("{i},{j}\n"));
            }
        }
    }
    std::fs::write(path, text).unwrap();
}

/// One case: the searching points, the second set, the radii (per point or one) and the box.
struct Case {
    name: &'static str,
    points: Vec<[f64; 3]>,
    against: Vec<[f64; 3]>,
    radii: Option<Vec<f64>>,
    radius: f64,
    periodic_box: Option<[f64; 3]>,
}

impl Case {
    fn all_points(&self) -> Vec<[f64; 3]> {
        [self.points.clone(), self.against.clone()].concat()
    }

    fn all_radii(&self) -> Vec<f64> {
        self.radii
            .clone()
            .unwrap_or_else(|| vec![self.radius; self.points.len() + self.against.len()])
    }

    fn expected(&self) -> Vec<Vec<u32>> {
        brute_force(
            &self.all_points(),
            self.points.len(),
            &self.all_radii(),
            self.periodic_box,
        )
    }

    /// The command-line arguments of its search, its files written to `folder`.
    fn arguments(&self, folder: &Path) -> Vec<String> {
        let points = folder.join("points.csv");
        write_points(&points, &self.points);
        let mut args = vec!["--points".to_string(), points.display().to_string()];
        if !self.against.is_empty() {
            let against = folder.join("against.csv");
            write_points(&against, &self.against);
            args.extend(["--against".into(), against.display().to_string()]);
        }
        match &self.radii {
            Some(radii) => {
                let (own, theirs) = radii.split_at(self.points.len());
                let path = folder.join("radii.txt");
                write_radii(&path, own);
                args.extend(["--radii".into(), path.display().to_string()]);
                if !self.against.is_empty() {
                    let path = folder.join("against-radii.txt");
                    write_radii(&path, theirs);
                    args.extend(["--against-radii".into(), path.display().to_string()]);
                }
            }
            None => args.extend(["--radius".into(), format!("{:?}", self.radius)]),
        }
        if let Some(l) = self.periodic_box {
            args.extend(["--box".into(), format!("{:?},{:?},{:?}", l[0], l[1], l[2])]);
        }
        args
    }

    fn problem<'a>(&self, points: &'a [[f64; 3]], radii: &'a [f64]) -> SearchProblem<'a> {
        SearchProblem {
            points,
            searching: self.points.len(),
            radius: radii.iter().copied().fold(0.0, f64::max),
            radii: self.radii.as_ref().map(|_| radii),
            periodic_box: self.periodic_box,
        }
    }
}

fn cases() -> Vec<Case> {
    let radius = 0.06;
    let fluid = random_points(1500, 1.0, [0.0; 3], 21);
    let boundary = random_points(600, 1.0, [0.0; 3], 22);
    let mut planted = across_the_box(radius);
    planted.extend(random_points(1200, 1.0, [0.0; 3], 23));
    let mut random = neighbench::rng::SplitMix64::new(24);
    let varied: Vec<f64> = (0..2100).map(|_| 0.02 + 0.06 * random.next_f64()).collect();
    vec![
        Case {
            name: "two-sets",
            points: fluid.clone(),
            against: boundary.clone(),
            radii: None,
            radius,
            periodic_box: None,
        },
        Case {
            name: "radii",
            points: fluid.clone(),
            against: Vec::new(),
            radii: Some(varied[..1500].to_vec()),
            radius,
            periodic_box: None,
        },
        Case {
            name: "periodic",
            points: planted.clone(),
            against: Vec::new(),
            radii: None,
            radius,
            periodic_box: Some([1.0; 3]),
        },
        Case {
            name: "all-three",
            points: fluid,
            against: boundary,
            radii: Some(varied),
            radius,
            periodic_box: Some([1.0; 3]),
        },
        // A box only 2.5 radii wide: two cells along each axis, which the stencil visits once.
        Case {
            name: "narrow-box",
            points: random_points(400, 0.99, [0.0; 3], 25),
            against: Vec::new(),
            radii: None,
            radius: 0.4,
            periodic_box: Some([1.0; 3]),
        },
    ]
}

#[test]
fn the_oracle_agrees_with_an_independent_brute_force_through_every_face_and_corner() {
    let periodic = cases().into_iter().find(|c| c.name == "periodic").unwrap();
    let expected = periodic.expected();
    // Every planted pair (2k, 2k + 1) is neighbours only through the box's sides.
    for k in 0..26 {
        let (near, across) = (2 * k, 2 * k + 1);
        assert!(
            expected[near].contains(&(across as u32)),
            "planted pair {k}"
        );
        let d: f64 = (0..3)
            .map(|a| periodic.points[near][a] - periodic.points[across][a])
            .map(|d| d * d)
            .sum::<f64>()
            .sqrt();
        assert!(d > 0.5, "pair {k} is near only through the box");
    }
    for case in cases() {
        let (points, radii) = (case.all_points(), case.all_radii());
        let problem = case.problem(&points, &radii);
        let candidate = NeighbourLists::from_unsorted(case.expected());
        let verification = verify_problem(&problem, &candidate, VerifyOptions::default()).unwrap();
        assert!(verification.identical(), "{}: {verification:?}", case.name);
        assert!(verification.reference_pairs > 0, "{}", case.name);
        // One pair dropped is named.
        let mut dropped = case.expected();
        let i = dropped.iter().position(|l| !l.is_empty()).unwrap();
        let j = dropped[i].remove(0);
        let verification = verify_problem(
            &problem,
            &NeighbourLists::from_unsorted(dropped),
            VerifyOptions::default(),
        )
        .unwrap();
        assert_eq!(verification.missing, 1, "{}", case.name);
        assert_eq!(verification.first_differences[0].id, i as u32);
        assert_eq!(verification.first_differences[0].missing[0].id, j);
    }
}

#[test]
fn a_coordinate_that_is_not_finite_is_refused_naming_its_set_and_row() {
    // A NaN is the neighbour of nothing, so lists that leave it out would pass: it is refused
    // before any judgement, in the searching set and in the set searched against alike.
    for case in cases() {
        let (mut points, radii) = (case.all_points(), case.all_radii());
        let empty = NeighbourLists::from_unsorted(vec![Vec::new(); case.points.len()]);
        for (k, value) in [(2, f64::NAN), (points.len() - 1, f64::INFINITY)] {
            let saved = points[k];
            points[k][1] = value;
            let problem = case.problem(&points, &radii);
            let error = verify_problem(&problem, &empty, VerifyOptions::default()).unwrap_err();
            let row = if k < case.points.len() {
                k
            } else {
                k - case.points.len()
            };
            let message = error.to_string();
            assert!(
                message.contains(&format!("points: row {row}: coordinates must be finite")),
                "{}: {message}",
                case.name
            );
            points[k] = saved;
        }
    }
}

#[test]
fn cpu_grid_equals_cpu_brute_on_every_extension() {
    for case in cases() {
        let (points, radii) = (case.all_points(), case.all_radii());
        let snapped = case.problem(&points, &radii).snap(|h| h, "t").unwrap();
        let input = snapped.input();
        assert!(!input.is_plain(), "{}", case.name);
        let brute = BruteForce.find(&input).unwrap();
        assert_eq!(brute.particles(), case.points.len());
        for cells_per_radius in [1, 2, 3] {
            let grid = UniformGrid::with_cells_per_radius(cells_per_radius)
                .find(&input)
                .unwrap();
            assert_eq!(grid, brute, "{} at {cells_per_radius}", case.name);
            let counted = UniformGrid::default().count_pairs(&input);
            assert_eq!(counted, brute.pairs(), "{}", case.name);
        }
        // On the snapped search the lists are the independent ones' but for pairs that the
        // snapping (at most 2√3 q, with the box's) moved across their radius.
        let problem = case.problem(&points, &radii);
        let expected = NeighbourLists::from_unsorted(case.expected());
        let q = snapped.lattice.spacing as f64;
        let mut moved = 0;
        for i in 0..case.points.len() {
            let (missing, extra) = sorted_difference(expected.neighbours(i), brute.neighbours(i));
            for j in missing.into_iter().chain(extra) {
                let gap = problem.distance(i, j as usize) - problem.pair_radius(i, j as usize);
                assert!(gap.abs() <= 4.0 * q, "{}: {i}, {j} is {gap} off", case.name);
                moved += 1;
            }
        }
        assert!(moved * 100 <= brute.pairs(), "{}: {moved} moved", case.name);
    }
}

#[test]
fn check_lists_passes_the_independent_lists_and_names_a_dropped_pair() {
    for case in cases() {
        let folder = folder(case.name);
        let arguments = case.arguments(&folder);
        let expected = case.expected();
        let lists = folder.join("pairs.csv");
        write_pairs(&lists, &expected, None);
        let report = folder.join("report.json");
        let mut args: Vec<&str> = vec!["check"];
        args.extend(arguments.iter().map(String::as_str));
        let lists_arg = lists.display().to_string();
        let report_arg = report.display().to_string();
        args.extend(["--lists", &lists_arg, "--report", &report_arg]);
        let output = neighbench(&args);
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert_eq!(output.status.code(), Some(0), "{}: {stdout}", case.name);
        let written: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        assert_eq!(written["candidate"]["status"], "identical", "{}", case.name);
        assert_eq!(written["particles"], case.points.len());
        if !case.against.is_empty() {
            assert_eq!(written["search"]["against_points"], case.against.len());
        }
        if case.periodic_box.is_some() {
            assert_eq!(written["search"]["periodic_box"][0], 1.0);
        }
        let i = expected.iter().position(|l| !l.is_empty()).unwrap();
        let j = expected[i][0];
        write_pairs(&lists, &expected, Some((i, j)));
        let output = neighbench(&args);
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert_eq!(output.status.code(), Some(1), "{}: {stdout}", case.name);
        let written: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        let first = &written["candidate"]["first_differences"][0];
        assert_eq!(first["id"], i, "{}", case.name);
        assert_eq!(first["missing"][0]["id"], j, "{}", case.name);
    }
}

#[test]
fn finders_are_compared_on_the_extensions_and_the_others_refused_by_name() {
    let case = cases().into_iter().find(|c| c.name == "all-three").unwrap();
    let folder = folder("finders");
    let arguments = case.arguments(&folder);
    let run = |extra: &[&str]| {
        let mut args: Vec<&str> = vec!["check"];
        args.extend(arguments.iter().map(String::as_str));
        args.extend_from_slice(extra);
        let output = neighbench(&args);
        (
            output.status.code(),
            String::from_utf8_lossy(&output.stdout).into_owned(),
            String::from_utf8_lossy(&output.stderr).into_owned(),
        )
    };
    let (code, stdout, _) = run(&["--finders", "cpu-grid,cpu-grid(cells_per_radius=2)"]);
    assert_eq!(code, Some(0), "{stdout}");
    assert_eq!(stdout.matches("identical").count(), 2, "{stdout}");
    assert!(stdout.contains("against 600 points"), "{stdout}");
    let (code, _, stderr) = run(&["--finders", "cpu-octree"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("cpu-octree searches one point set") && stderr.contains("periodic box"),
        "{stderr}"
    );
    // From the default list the others are skipped with the reason.
    let (code, stdout, _) = run(&[]);
    assert_eq!(code, Some(0), "{stdout}");
    assert!(
        stdout.contains("cpu-kdtree searches one point set"),
        "{stdout}"
    );
    let (code, _, stderr) = run(&["--reference", "cpu-verlet"]);
    assert_eq!(code, Some(2), "{stderr}");
    // bench times them too.
    let mut args: Vec<&str> = vec!["bench"];
    args.extend(arguments.iter().map(String::as_str));
    args.extend(["--finders", "cpu-grid", "--repeat", "2"]);
    let output = neighbench(&args);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("periodic box 1 x 1 x 1"), "{stdout}");
}

#[test]
fn searches_with_no_single_answer_are_refused_naming_the_flag() {
    let folder = folder("refusals");
    let points = random_points(50, 1.0, [0.0; 3], 3);
    let path = folder.join("points.csv");
    write_points(&path, &points);
    let p = path.display().to_string();
    let radii = folder.join("radii.txt");
    write_radii(&radii, &[0.1; 49]);
    let r = radii.display().to_string();
    let cases: [(&[&str], &str); 5] = [
        (&["--radius", "0.5", "--box", "1"], "--box"),
        (&["--radius", "0.1", "--box", "0.5"], "--points"),
        (&["--radius", "0.1", "--box", "1,1"], "--box"),
        (&["--radii", &r], "--radii"),
        (&[], "--radius"),
    ];
    for (extra, flag) in cases {
        let mut args = vec!["check", "--points", &p];
        args.extend_from_slice(extra);
        let output = neighbench(&args);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{extra:?}: {stderr}");
        assert!(stderr.contains(flag), "{extra:?}: {stderr}");
    }
}
