//! `neighbench check --lists`: other codes' neighbour lists against the exact reference. Lists
//! computed in f64 on the points as given (as scipy's cKDTree computes them; written here in
//! plain Rust) pass by default on random and lattice clouds; f32 lists from a tank far from
//! the origin pass with `--precision f32` only; our own finders' lists, on the snapped points,
//! pass with `--points-as snapped`; a candidate with one pair missing and one extra is named
//! pair by pair; bad lists are refused with their line; a candidate that uses `<` differs
//! exactly at the ties, which the band calls boundary and the snapped points call errors.

mod common;

use std::path::{Path, PathBuf};

use common::{Cloud, gpu_or_skip, neighbench, random_points, side_for};
use neighbench::neighbours::NeighbourLists;
use neighbench::solvers::{Device, FINDERS};
use neighbench::verify::{JudgedOn, VerifyOptions, verify_with};

fn folder(test: &str) -> PathBuf {
    let folder = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("check-lists")
        .join(test);
    std::fs::create_dir_all(&folder).unwrap();
    folder
}

fn write_points(path: &Path, points: &[[f64; 3]]) {
    let mut text = String::from("x,y,z\n");
    for p in points {
        // `{:?}` prints the shortest text that reads back to the same f64.
        text.push_str(&format!("{:?},{:?},{:?}\n", p[0], p[1], p[2]));
    }
    std::fs::write(path, text).unwrap();
}

/// The lists as ordered pairs, as unordered pairs (`i < j`) and as CSR JSON.
fn write_lists(folder: &Path, name: &str, lists: &NeighbourLists) -> [PathBuf; 3] {
    let (mut ordered, mut unordered) = (String::from("i,j\n"), String::new());
    for i in 0..lists.particles() {
        for &j in lists.neighbours(i) {
            ordered.push_str(&format!("{i},{j}\n"));
            if (i as u32) < j {
                unordered.push_str(&format!("{i},{j}\n"));
            }
        }
    }
    let csr = serde_json::json!({"offsets": lists.offsets, "ids": lists.ids});
    let paths = [
        folder.join(format!("{name}-ordered.csv")),
        folder.join(format!("{name}-unordered.csv")),
        folder.join(format!("{name}.json")),
    ];
    std::fs::write(&paths[0], ordered).unwrap();
    std::fs::write(&paths[1], unordered).unwrap();
    std::fs::write(&paths[2], csr.to_string()).unwrap();
    paths
}

/// Runs `check --points --radius --lists --report` (plus `extra` arguments); returns the exit
/// code, stderr and the report (when one was written).
fn check(
    points: &Path,
    radius: impl ToString,
    lists: &Path,
    extra: &[&str],
) -> (i32, String, Option<serde_json::Value>) {
    let report = lists.with_extension("report.json");
    let _ = std::fs::remove_file(&report);
    let radius = radius.to_string();
    let mut args = vec![
        "check",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        &radius,
        "--lists",
        lists.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let output = neighbench(&args);
    let written = std::fs::read_to_string(&report)
        .ok()
        .map(|text| serde_json::from_str(&text).unwrap());
    (
        output.status.code().unwrap(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
        written,
    )
}

#[test]
fn every_finders_lists_in_every_format_check_as_identical() {
    let folder = folder("finders");
    let radius = 0.05;
    let points = random_points(3000, side_for(3000, radius, 20.0), [1.0, -2.0, 0.5], 77);
    let cloud = Cloud::new(radius as f32, &points);
    let points_path = folder.join("cloud.csv");
    write_points(&points_path, &points);
    let gpu = gpu_or_skip("every_finders_lists_in_every_format_check_as_identical").is_some();
    for entry in FINDERS.iter().filter(|f| f.device == Device::Cpu || gpu) {
        let lists = entry
            .create_default()
            .unwrap()
            .find(&cloud.input())
            .unwrap();
        assert!(
            lists.pairs() > 20_000,
            "{}: {} pairs",
            entry.name,
            lists.pairs()
        );
        let formats = ["csv_ordered_pairs", "csv_unordered_pairs", "csr_json"];
        for (path, format) in write_lists(&folder, entry.name, &lists).iter().zip(formats) {
            // Our finders search the snapped points: judged there, they must be identical.
            let (code, stderr, report) = check(
                &points_path,
                cloud.radius,
                path,
                &["--points-as", "snapped"],
            );
            assert_eq!(code, 0, "{} as {format}: {stderr}", entry.name);
            let candidate = &report.unwrap()["candidate"];
            assert_eq!(
                candidate["status"], "identical",
                "{}: {candidate}",
                entry.name
            );
            assert_eq!(candidate["format"], format);
            assert_eq!(candidate["pairs"], lists.pairs());
        }
    }
}

/// The lists of `d² <= h²` computed in f64 on the points as given, by all pairs: what a
/// correct f64 code (scipy's cKDTree, freud) returns.
fn f64_lists(points: &[[f64; 3]], radius: f64) -> NeighbourLists {
    let rows = (0..points.len())
        .map(|i| {
            (0..points.len())
                .filter(|&j| {
                    let d2: f64 = (0..3).map(|k| (points[i][k] - points[j][k]).powi(2)).sum();
                    j != i && d2 <= radius * radius
                })
                .map(|j| j as u32)
                .collect()
        })
        .collect();
    NeighbourLists::from_unsorted(rows)
}

/// A small cloud, its f64 lists as ordered pairs, and the lists.
fn cloud_and_pairs(folder: &Path) -> (PathBuf, f64, Vec<(u32, u32)>, NeighbourLists) {
    let radius = 0.1;
    let points = random_points(400, side_for(400, radius, 15.0), [0.0; 3], 5);
    let path = folder.join("cloud.csv");
    write_points(&path, &points);
    let lists = f64_lists(&points, radius);
    let pairs = (0..lists.particles())
        .flat_map(|i| lists.neighbours(i).iter().map(move |&j| (i as u32, j)))
        .collect();
    (path, radius, pairs, lists)
}

fn pairs_file(path: &Path, pairs: &[(u32, u32)]) {
    let text: String = pairs.iter().map(|(i, j)| format!("{i},{j}\n")).collect();
    std::fs::write(path, text).unwrap();
}

#[test]
fn one_missing_and_one_extra_pair_are_each_named() {
    let folder = folder("missing-extra");
    let (points, radius, mut pairs, lists) = cloud_and_pairs(&folder);
    let removed = pairs.remove(pairs.len() / 2);
    // A pair far apart: the first particle and the one with no list in common.
    let far = (0..lists.particles() as u32)
        .find(|&j| j != 0 && !lists.neighbours(0).contains(&j))
        .unwrap();
    pairs.push((0, far));
    let path = folder.join("candidate.csv");
    pairs_file(&path, &pairs);
    let (code, stderr, report) = check(&points, radius, &path, &[]);
    assert_eq!(code, 1, "{stderr}");
    let candidate = report.unwrap()["candidate"].clone();
    assert_eq!(candidate["status"], "different");
    assert_eq!(
        (candidate["missing"].as_u64(), candidate["extra"].as_u64()),
        (Some(1), Some(1))
    );
    let differences = candidate["first_differences"].as_array().unwrap();
    let of = |id: u32| differences.iter().find(|d| d["id"] == id).unwrap();
    assert_eq!(of(removed.0)["missing"][0]["id"], removed.1);
    assert!(of(removed.0)["missing"][0]["distance"].as_f64().unwrap() <= radius);
    assert_eq!(of(0)["extra"][0]["id"], far);
    assert!(of(0)["extra"][0]["distance"].as_f64().unwrap() > radius);
}

#[test]
fn bad_lists_are_refused_naming_the_line() {
    let folder = folder("bad");
    let (points, radius, pairs, _) = cloud_and_pairs(&folder);
    let line_of_tenth = 11; // the tenth pair, after the header line `i,j`
    for (name, bad, words) in [
        ("self", "7,7", "particle 7 lists itself, as 1 of the 400"),
        ("range", "3,400", "out of range"),
        ("word", "3,seven", "not a particle id"),
    ] {
        let mut text = String::from("i,j\n");
        for (k, (i, j)) in pairs.iter().enumerate() {
            text.push_str(&if k == 9 {
                format!("{bad}\n")
            } else {
                format!("{i},{j}\n")
            });
        }
        let path = folder.join(format!("{name}.csv"));
        std::fs::write(&path, text).unwrap();
        let (code, stderr, report) = check(&points, radius, &path, &[]);
        assert_eq!(code, 2, "{name}: {stderr}");
        assert!(report.is_none(), "{name}: no report on bad input");
        assert!(
            stderr.contains(&format!("line {line_of_tenth}")) && stderr.contains(words),
            "{name}: {stderr}"
        );
    }
    let path = folder.join("repeat.csv");
    let mut repeated = pairs.clone();
    repeated.push(pairs[3]);
    pairs_file(&path, &repeated);
    let (code, stderr, _) = check(&points, radius, &path, &[]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("repeats line 4"), "{stderr}");
}

/// Lists in which every particle names itself (scipy's `query_ball_point`, freud with
/// `exclude_ii=False`, SPH codes whose density sum runs over the list) pass, with those
/// entries dropped and the report saying so, as pairs and as CSR; the same lists less one pair
/// still miss it.
#[test]
fn lists_that_name_every_particle_itself_pass_and_say_so() {
    let folder = folder("self");
    let (points, radius, pairs, lists) = cloud_and_pairs(&folder);
    let mut with_self = pairs.clone();
    with_self.extend((0..lists.particles() as u32).map(|i| (i, i)));
    let path = folder.join("with-self.csv");
    pairs_file(&path, &with_self);
    let (code, stderr, report) = check(&points, radius, &path, &[]);
    assert_eq!(code, 0, "{stderr}");
    let candidate = &report.unwrap()["candidate"];
    assert_eq!(candidate["status"], "identical", "{candidate}");
    assert_eq!(candidate["listed_self"], true, "{candidate}");
    assert_eq!(candidate["pairs"], lists.pairs());
    let mut offsets = vec![0u64];
    let mut ids = Vec::new();
    for i in 0..lists.particles() {
        // The particle itself among its neighbours, in order, as a sorted ball query has it.
        let mut row: Vec<u32> = lists.neighbours(i).to_vec();
        row.push(i as u32);
        row.sort_unstable();
        ids.extend(row);
        offsets.push(ids.len() as u64);
    }
    let csr = folder.join("with-self.json");
    std::fs::write(
        &csr,
        serde_json::json!({"offsets": offsets, "ids": ids}).to_string(),
    )
    .unwrap();
    let output = neighbench(&[
        "check",
        "--points",
        points.to_str().unwrap(),
        "--radius",
        &radius.to_string(),
        "--lists",
        csr.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(0), "{stdout}");
    assert!(
        stdout.contains("every particle lists itself: read as lists that include it"),
        "{stdout}"
    );
    // Plain lists do not claim it.
    let plain = folder.join("plain.csv");
    pairs_file(&plain, &pairs);
    let (code, stderr, report) = check(&points, radius, &plain, &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(report.unwrap()["candidate"].get("listed_self").is_none());
    // One pair less is missing, self entries or not.
    with_self.remove(0);
    pairs_file(&path, &with_self);
    let (code, stderr, report) = check(&points, radius, &path, &[]);
    assert_eq!(code, 1, "{stderr}");
    assert_eq!(report.unwrap()["candidate"]["missing"], 1);
}

/// A lattice cloud with exact ties: points at multiples of 1/8 and `h = 5/8`, so that axis
/// neighbours 5 steps apart and 3-4-5 diagonals lie exactly at `h`.
fn tie_cloud() -> (Vec<[f64; 3]>, f64) {
    let mut points = Vec::new();
    for x in 0..9 {
        for y in 0..7 {
            for z in 0..3 {
                points.push([x as f64 * 0.125, y as f64 * 0.125, z as f64 * 0.5]);
            }
        }
    }
    (points, 0.625)
}

/// The lists of `d² < h²` in f64: what a library with a strict predicate returns.
fn strict_lists(points: &[[f64; 3]], radius: f64) -> (NeighbourLists, u64) {
    let bound = radius * radius;
    let mut ties = 0;
    let mut rows = vec![Vec::new(); points.len()];
    for i in 0..points.len() {
        for j in 0..points.len() {
            let d2: f64 = (0..3).map(|k| (points[i][k] - points[j][k]).powi(2)).sum();
            if i != j && d2 < bound {
                rows[i].push(j as u32);
            }
            if i != j && d2 == bound {
                ties += 1;
            }
        }
    }
    (NeighbourLists::from_unsorted(rows), ties)
}

#[test]
fn a_strict_predicate_differs_exactly_at_the_ties_boundary_as_given_errors_when_snapped() {
    let folder = folder("ties");
    let (points, radius) = tie_cloud();
    let points_path = folder.join("lattice.csv");
    write_points(&points_path, &points);
    let (strict, ties) = strict_lists(&points, radius);
    assert!(ties > 100, "the cloud has {ties} ties");
    let [path, _, json] = write_lists(&folder, "strict", &strict);

    let (code, stderr, report) = check(&points_path, radius, &path, &["--points-as", "snapped"]);
    assert_eq!(code, 1, "{stderr}");
    let candidate = report.unwrap()["candidate"].clone();
    assert_eq!(candidate["missing"], ties);
    assert_eq!(candidate["extra"], 0);
    for difference in candidate["first_differences"].as_array().unwrap() {
        for missing in difference["missing"].as_array().unwrap() {
            assert_eq!(missing["distance"].as_f64().unwrap(), radius, "{missing}");
        }
    }

    for lists in [&path, &json] {
        let (code, stderr, report) = check(&points_path, radius, lists, &[]);
        assert_eq!(code, 0, "{stderr}");
        let candidate = report.unwrap()["candidate"].clone();
        assert_eq!(candidate["status"], "boundary");
        assert_eq!(candidate["boundary"], ties);
        assert_eq!(candidate["ties"], ties);
        assert_eq!(candidate["smallest_passing_band"], 0.0);
        assert_eq!(
            (candidate["missing"].as_u64(), candidate["extra"].as_u64()),
            (Some(0), Some(0))
        );
        assert!(
            stderr.is_empty() || !stderr.contains("DIFFERENT"),
            "{stderr}"
        );
    }

    // The library says the same.
    let verification = neighbench::verify(&points, radius, &strict).unwrap();
    assert!(verification.passed() && !verification.identical());
    assert_eq!(verification.boundary, ties);
    let options = VerifyOptions {
        judged_on: JudgedOn::Snapped,
        ..VerifyOptions::default()
    };
    assert!(
        !verify_with(&points, radius, &strict, options)
            .unwrap()
            .passed()
    );
}

#[test]
fn correct_f64_lists_pass_by_default_on_random_and_lattice_clouds() {
    let folder = folder("f64");
    let random = random_points(2000, 0.25, [0.3, -0.1, 7.0], 11);
    // A lattice whose spacing (0.01, not a binary fraction) divides h = 0.02: many pairs lie
    // within rounding of h, where f64 arithmetic and the exact predicate may part.
    let lattice: Vec<[f64; 3]> = (0..12 * 12 * 12)
        .map(|i| {
            [
                (i % 12) as f64 * 0.01,
                (i / 12 % 12) as f64 * 0.01,
                (i / 144) as f64 * 0.01,
            ]
        })
        .collect();
    for (name, points, radius, near) in [
        ("random", random, 0.025, false),
        ("lattice", lattice, 0.02, true),
    ] {
        let points_path = folder.join(format!("{name}.csv"));
        write_points(&points_path, &points);
        let lists = f64_lists(&points, radius);
        let [path, unordered, _] = write_lists(&folder, name, &lists);
        for lists_path in [&path, &unordered] {
            let (code, stderr, report) = check(&points_path, radius, lists_path, &[]);
            assert_eq!(code, 0, "{name}: {stderr}");
            let report = report.unwrap();
            let candidate = &report["candidate"];
            assert_eq!(
                (candidate["missing"].as_u64(), candidate["extra"].as_u64()),
                (Some(0), Some(0)),
                "{name}: {candidate}"
            );
            assert_eq!(candidate["judged_on"], "given");
            assert_eq!(candidate["precision"], "f64");
            assert!(candidate["band"].as_f64().unwrap() < 1e-14, "{candidate}");
            // One reference count everywhere: the header's is the candidate's.
            assert_eq!(report["reference_pairs"], candidate["reference_pairs"]);
            assert_eq!(report["radius"].as_f64(), Some(radius));
            assert!(
                candidate["computed_on"]
                    .as_str()
                    .unwrap()
                    .contains("points as given")
            );
            assert_eq!(
                candidate["warnings"].is_array(),
                near,
                "{name}: {candidate}"
            );
        }
        // One pair dropped fails, naming it.
        let mut pairs: Vec<(u32, u32)> = (0..lists.particles())
            .flat_map(|i| lists.neighbours(i).iter().map(move |&j| (i as u32, j)))
            .collect();
        let dropped = pairs.remove(pairs.len() / 3);
        let dropped_path = folder.join(format!("{name}-dropped.csv"));
        pairs_file(&dropped_path, &pairs);
        let (code, stderr, report) = check(&points_path, radius, &dropped_path, &[]);
        assert_eq!(code, 1, "{name}: {stderr}");
        let candidate = report.unwrap()["candidate"].clone();
        assert_eq!(candidate["missing"], 1, "{name}: {candidate}");
        assert_eq!(candidate["first_differences"][0]["id"], dropped.0);
        assert_eq!(
            candidate["first_differences"][0]["missing"][0]["id"],
            dropped.1
        );
    }
}

#[test]
fn f32_lists_of_a_tank_far_from_the_origin_pass_only_within_the_f32_band() {
    let folder = folder("tank");
    let radius = 0.05;
    let points = random_points(5000, 0.5, [100.0, 100.0, 100.0], 23);
    let points_path = folder.join("tank.csv");
    write_points(&points_path, &points);
    // An f32 search: coordinates, differences and sums in f32.
    let single: Vec<[f32; 3]> = points.iter().map(|p| p.map(|v| v as f32)).collect();
    let bound = (radius as f32) * (radius as f32);
    let rows: Vec<Vec<u32>> = (0..single.len())
        .map(|i| {
            (0..single.len())
                .filter(|&j| {
                    let d2: f32 = (0..3).map(|k| (single[i][k] - single[j][k]).powi(2)).sum();
                    j != i && d2 <= bound
                })
                .map(|j| j as u32)
                .collect()
        })
        .collect();
    let lists = NeighbourLists::from_unsorted(rows);
    let [path, _, _] = write_lists(&folder, "f32", &lists);
    let (code, stderr, report) = check(&points_path, radius, &path, &[]);
    assert_eq!(
        code, 1,
        "f32 rounding 100 m out is far outside the f64 band: {stderr}"
    );
    let needed = report.unwrap()["candidate"]["smallest_passing_band"]
        .as_f64()
        .unwrap();
    let (code, stderr, report) = check(&points_path, radius, &path, &["--precision", "f32"]);
    assert_eq!(code, 0, "{stderr}");
    let candidate = report.unwrap()["candidate"].clone();
    assert_eq!(candidate["status"], "boundary", "{candidate}");
    let band = candidate["band"].as_f64().unwrap();
    assert!(
        needed > 0.0 && needed <= band,
        "needed {needed}, band {band}"
    );
    // One wrong pair outside the band still fails.
    let far = (1..lists.particles() as u32)
        .find(|&j| !lists.neighbours(0).contains(&j))
        .unwrap();
    let mut rows: Vec<Vec<u32>> = (0..lists.particles())
        .map(|i| lists.neighbours(i).to_vec())
        .collect();
    rows[0].push(far);
    rows[far as usize].push(0);
    let [wrong, _, _] = write_lists(&folder, "f32-wrong", &NeighbourLists::from_unsorted(rows));
    let (code, stderr, _) = check(&points_path, radius, &wrong, &["--precision", "f32"]);
    assert_eq!(code, 1, "{stderr}");
}

#[test]
fn the_radius_as_typed_is_the_radius_and_snapped_points_can_be_written() {
    let folder = folder("radius");
    // 0.1 rounds up in f32 by 1.5e-9: a pair 1e-12 beyond 0.1 is no pair.
    let points = [[0.0, 0.0, 0.0], [0.1 + 1e-12, 0.0, 0.0], [5.0, 0.0, 0.0]];
    let points_path = folder.join("two.csv");
    write_points(&points_path, &points);
    let none = folder.join("none.csv");
    std::fs::write(&none, "i,j\n").unwrap();
    let (code, stderr, report) = check(&points_path, "0.1", &none, &[]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(report.unwrap()["candidate"]["status"], "identical");
    let pair = folder.join("pair.csv");
    std::fs::write(&pair, "0,1\n").unwrap();
    let (code, stderr, _) = check(&points_path, "0.1", &pair, &[]);
    assert_eq!(code, 1, "{stderr}");

    let snapped = folder.join("snapped.csv");
    let output = neighbench(&[
        "check",
        "--points",
        points_path.to_str().unwrap(),
        "--radius",
        "0.1",
        "--lists",
        none.to_str().unwrap(),
        "--write-snapped",
        snapped.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(0));
    let read = neighbench::points::read_points(&snapped).unwrap();
    let cloud = Cloud::new(0.1, &points);
    let expected: Vec<[f64; 3]> = cloud
        .positions
        .iter()
        .map(|p| cloud.lattice.to_world(*p))
        .collect();
    assert_eq!(
        read, expected,
        "the file holds the lattice's points exactly"
    );
}

#[test]
fn numpy_written_points_and_pairs_check_as_identical_in_every_layout() {
    // Written by NumPy itself: scripts/npy-fixtures.py (its docstring says what each file is).
    // Copied, since the reports are written beside the lists.
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/npy");
    let fixtures = folder("numpy");
    for entry in std::fs::read_dir(&committed).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, fixtures.join(path.file_name().unwrap())).unwrap();
    }
    let points = fixtures.join("points.npy");
    let csv = fixtures.join("points-extra-columns.csv");
    let archive = fixtures.join("points.npz");
    let records = fixtures.join("points-records.npy");
    for (points, lists) in [
        (&points, "pairs-ordered.npy"),
        (&points, "pairs-unordered.npy"),
        (&csv, "pairs-ordered.npy"),
        (&archive, "lists-csr.npz"),
        (&records, "pairs-unordered.npy"),
    ] {
        let (code, stderr, report) = check(points, "0.125", &fixtures.join(lists), &[]);
        assert_eq!(code, 0, "{} with {lists}: {stderr}", points.display());
        let candidate = &report.unwrap()["candidate"];
        assert_eq!(candidate["status"], "identical", "{candidate}");
        assert_eq!(candidate["pairs"], 650, "{candidate}");
        let format = candidate["format"].as_str().unwrap();
        let expected = if lists.ends_with(".npz") {
            "npz_csr"
        } else {
            "npy_"
        };
        assert!(format.starts_with(expected), "{format}");
    }
    // The same points every way they are stored: f64 C order, CSV by column name, a .npz
    // archive, f32 Fortran.
    let read = neighbench::points::read_points(&points).unwrap();
    assert_eq!(read.len(), 300);
    assert_eq!(neighbench::points::read_points(&csv).unwrap(), read);
    assert_eq!(neighbench::points::read_points(&archive).unwrap(), read);
    let single: Vec<[f64; 3]> = read.iter().map(|p| p.map(|v| v as f32 as f64)).collect();
    let fortran = neighbench::points::read_points(&fixtures.join("points-f4-fortran.npy")).unwrap();
    assert_eq!(fortran, single, "Fortran order is read row by row");
    // Record arrays: fields x, y (big-endian) and z among an id, text, a flag, a half float and
    // an aligned dtype's padding; and a float32 3-vector field `pos` beside `vel` and `mass`.
    assert_eq!(neighbench::points::read_points(&records).unwrap(), read);
    let vectors = neighbench::points::read_points(&fixtures.join("points-records-pos.npy"));
    assert_eq!(vectors.unwrap(), single, "the field pos, in float32");
    // Archives as simulation codes save them: arrays x, y and z beside an id, and float32
    // `positions` beside velocities and masses.
    let components = neighbench::points::read_points(&fixtures.join("points-xyz.npz"));
    assert_eq!(components.unwrap(), read, "arrays x, y and z");
    let named = neighbench::points::read_points(&fixtures.join("points-positions.npz"));
    assert_eq!(named.unwrap(), single, "the array positions, in float32");
    // numpy.savetxt at its defaults, with no header: three columns, x, y, z.
    let savetxt = neighbench::points::read_points(&fixtures.join("points-savetxt.txt"));
    assert_eq!(savetxt.unwrap(), read, "numpy.savetxt's default text");
    // Text through gzip, as numpy.savetxt writes a name ending in .gz: read as the name less
    // its .gz says.
    let gzipped = fixtures.join("points.csv.gz");
    assert_eq!(neighbench::points::read_points(&gzipped).unwrap(), read);
    let (code, stderr, report) = check(
        &gzipped,
        "0.125",
        &fixtures.join("pairs-unordered.csv.gz"),
        &[],
    );
    assert_eq!(code, 0, "{stderr}");
    let candidate = &report.unwrap()["candidate"];
    assert_eq!(candidate["status"], "identical", "{candidate}");
    assert_eq!(candidate["format"], "csv_unordered_pairs", "{candidate}");
    // Pairs as a record array are refused by name, not read as two columns by chance.
    let (code, stderr, _) = check(&points, "0.125", &fixtures.join("pairs-records.npy"), &[]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("structured array with the fields i, j"),
        "{stderr}"
    );
    // A pair file given as points, and points given as pairs, are refused by shape.
    let (code, stderr, _) = check(&fixtures.join("pairs-ordered.npy"), "0.125", &points, &[]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("shape"), "{stderr}");
}

/// LAMMPS's own pairs (`scripts/lammps-fixtures.py`: a dump local of compute property/local
/// patom1 patom2, a half list in a periodic box) check as identical on its dumps of the atoms
/// and on its data file of them,
/// whose ids map the pairs onto points, with the box given, and as different without it; a
/// pair dropped is named by its point; the same pairs against points with no atom ids, naming
/// an atom the points lack, or with a second set that shares the ids, are refused by what is
/// wrong (a search with such sets and no LAMMPS pairs runs).
#[test]
fn lammps_pairs_check_against_its_dump_of_atoms() {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/lammps");
    let folder = folder("lammps");
    let (atoms, pairs) = (fixtures.join("atoms.dump"), fixtures.join("pairs.dump"));
    // The report is written beside the lists: a copy in the test's own folder.
    let copied = folder.join("pairs.dump");
    std::fs::copy(&pairs, &copied).unwrap();
    let (code, stderr, report) = check(&atoms, 1.5, &copied, &["--box", "10"]);
    assert_eq!(code, 0, "{stderr}");
    let candidate = report.unwrap()["candidate"].clone();
    assert_eq!(candidate["status"], "identical");
    assert_eq!(candidate["format"], "lammps_unordered_pairs");
    let text = std::fs::read_to_string(&pairs).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let entries: u64 = lines[3].parse().unwrap();
    assert_eq!(lines.len() as u64, 9 + entries);
    assert_eq!(candidate["pairs"], 2 * entries);
    // The same atoms as dump atom's scaled positions, and as write_data's data file.
    for points in ["scaled.dump", "atoms.data"] {
        let (code, stderr, report) = check(&fixtures.join(points), 1.5, &copied, &["--box", "10"]);
        assert_eq!(code, 0, "{points}: {stderr}");
        assert_eq!(
            report.unwrap()["candidate"]["status"],
            "identical",
            "{points}"
        );
    }
    // Without the box, the pairs across its faces are extra, and the dump's periodic box is
    // named as the --box to give.
    let (code, _, report) = check(&atoms, 1.5, &copied, &[]);
    assert_eq!(code, 1);
    let candidate = report.unwrap()["candidate"].clone();
    assert!(candidate["extra"].as_u64().unwrap() > 0, "{candidate}");
    assert_eq!(candidate["missing"], 0);
    let warnings = candidate["warnings"].to_string();
    assert!(warnings.contains("check with --box 10,10,10"), "{warnings}");

    // Row 0 of the entries is line 10: dropped, and the count one less.
    let (i, j) = lines[9].split_once(' ').unwrap();
    let (i, j): (u64, u64) = (i.trim().parse().unwrap(), j.trim().parse().unwrap());
    let mut dropped: Vec<String> = lines.iter().map(|line| line.to_string()).collect();
    dropped.remove(9);
    dropped[3] = (entries - 1).to_string();
    let path = folder.join("dropped.dump");
    std::fs::write(&path, dropped.join("\n")).unwrap();
    let (code, stderr, report) = check(&atoms, 1.5, &path, &["--box", "10"]);
    assert_eq!(code, 1, "{stderr}");
    let candidate = report.unwrap()["candidate"].clone();
    assert_eq!(
        (candidate["missing"].as_u64(), candidate["extra"].as_u64()),
        (Some(2), Some(0))
    );
    // Atom ids 1 to 400 are points 0 to 399.
    let differences = candidate["first_differences"].as_array().unwrap();
    let (low, high) = (i.min(j) - 1, i.max(j) - 1);
    assert_eq!(differences[0]["id"], low);
    assert_eq!(differences[0]["missing"][0]["id"], high);

    let mut unknown = lines
        .iter()
        .map(|line| line.to_string())
        .collect::<Vec<_>>();
    unknown[10] = "401 3".into();
    let path = folder.join("unknown.dump");
    std::fs::write(&path, unknown.join("\n")).unwrap();
    let (code, stderr, _) = check(&atoms, 1.5, &path, &["--box", "10"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("line 11") && stderr.contains("`401` is not the id of an atom"),
        "{stderr}"
    );

    // The same atoms again as a second set: their ids cannot say which set a pair means.
    let (code, stderr, _) = check(
        &atoms,
        1.5,
        &copied,
        &["--against", atoms.to_str().unwrap()],
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("their ids distinct"), "{stderr}");

    let output = common::neighbench(&[
        "check",
        "--points",
        atoms.to_str().unwrap(),
        "--against",
        atoms.to_str().unwrap(),
        "--radius",
        "1.5",
        "--finders",
        "cpu-grid",
    ]);
    // Without LAMMPS pairs, the shared ids do not matter: the search runs.
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );

    let csv = folder.join("atoms.csv");
    let points = neighbench::points::read_points(&atoms).unwrap();
    write_points(&csv, &points);
    let (code, stderr, _) = check(&csv, 1.5, &copied, &["--box", "10"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("names atoms by their LAMMPS ids"),
        "{stderr}"
    );
}

/// A cloud more support radii across than the lattice holds (a channel 12,000 radii long):
/// its f64 lists are judged on the points as given, identical, and one pair short is named;
/// the finders, which search the lattice, are refused on it by the extent.
#[test]
fn lists_of_a_cloud_too_wide_for_the_lattice_are_judged_as_given() {
    let folder = folder("wide");
    let radius = 0.05;
    // Clusters of 20 in cubes of 0.2 m, every 4 m along x: 600 m in all.
    let mut points = random_points(3000, 0.2, [0.0; 3], 11);
    for (k, point) in points.iter_mut().enumerate() {
        point[0] += (k % 150) as f64 * 4.0;
    }
    let path = folder.join("channel.csv");
    write_points(&path, &points);
    let lists = f64_lists(&points, radius);
    assert!(lists.pairs() > 1000, "{}", lists.pairs());
    let [ordered, unordered, _] = write_lists(&folder, "channel", &lists);
    for lists_path in [&ordered, &unordered] {
        let (code, stderr, report) = check(&path, radius, lists_path, &[]);
        assert_eq!(code, 0, "{stderr}");
        assert_eq!(report.unwrap()["candidate"]["status"], "identical");
    }
    let mut pairs: Vec<(u32, u32)> = (0..lists.particles())
        .flat_map(|i| lists.neighbours(i).iter().map(move |&j| (i as u32, j)))
        .collect();
    let removed = pairs.remove(pairs.len() / 3);
    let short = folder.join("short.csv");
    pairs_file(&short, &pairs);
    let (code, stderr, report) = check(&path, radius, &short, &[]);
    assert_eq!(code, 1, "{stderr}");
    let candidate = report.unwrap()["candidate"].clone();
    assert_eq!(candidate["missing"], 1);
    assert_eq!(candidate["first_differences"][0]["id"], removed.0);
    let (code, stderr, _) = check(&path, radius, &ordered, &["--finders", "cpu-grid"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("exact-lattice limit"), "{stderr}");
}
