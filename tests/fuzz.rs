//! Property tests that feed random bytes and random near-valid mutations to every reader of
//! user input: point files (CSV, VTK, PLY, XYZ, LAMMPS dumps and data files, NumPy arrays and record arrays), configs, candidate lists (LAMMPS dumps local among them) and results files. Every
//! input must be accepted or refused with an error, never a panic. `NEIGHBENCH_FUZZ_CASES`
//! sets the cases per property (default 2,000; more for a longer hunt).

use neighbench::config::Config;
use neighbench::points::{PointFormat, parse_points};
use neighbench::results::RunResults;
use neighbench::verify::{parse_csr_json, parse_lammps_pairs, parse_pairs_csv};
use proptest::prelude::*;

fn cases() -> u32 {
    std::env::var("NEIGHBENCH_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000)
}

const CSV: &str = "x,y,z\n0,0,0\n1,0.5,0\n0.25,1e-3,-2\n";
const VTK: &str = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 0 0 0 1 0\nVERTICES 3 6\n1 0\n1 1\n1 2\n";
const PLY: &str = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 1 1\n3 0 1 1\n";
const XYZ: &str = "2\nLattice=\"1 0 0 0 1 0 0 0 1\" Properties=species:S:1:vel:R:3:pos:R:3\nH 0 0 0 0.5 0.5 0.5\nO 1 1 1 0.25 0 1e-3\n";
const LAMMPS: &str = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS xy xz yz pp pp pp\n-1 12 2\n0 11 -1\n0 10 1\nITEM: ATOMS id type xs ys zs\n2 1 0.5 0.5 0.5\n1 1 0 0.25 1\n";
const LAMMPS_LOCAL: &str = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n2\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\nITEM: ENTRIES c_p[1] c_p[2]\n1 2 \n2 3 \n";
const LAMMPS_DATA: &str = "LAMMPS data file\n\n2 atoms\n1 atom types\n\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms # full\n\n2 1 1 0.5 0.1 0.2 0.3 0 0 0\n1 1 1 -0.5 0.4 0.5 0.6\n\nVelocities\n\n1 0 0 0\n";
const CONFIG: &str = r#"{"name": "f", "scene": {"kind": "dam_break", "particles": [100, 200],
    "column_width": 0.1, "column_depth": 0.05, "tank": [0.4, 0.25, 0.05]},
    "sph": {"gas_stiffness": 300}, "steps": 3, "reorder_every": [0, 0.01],
    "obstacles": [{"shape": "box", "size": [0.02, 0.02, 0.02], "centre": [0.3, 0.02, 0.02]}]}"#;
const PAIRS: &str = "i,j\n0,1\n1,0\n1,2\n2,1\n";
const CSR: &str = r#"{"offsets": [0, 1, 3, 4], "ids": [1, 0, 2, 1]}"#;

/// A `.npy` file of `header` (version 1) and `body`.
fn npy(header: &str, body: &[u8]) -> Vec<u8> {
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend((header.len() as u16).to_le_bytes());
    bytes.extend(header.as_bytes());
    bytes.extend(body);
    bytes
}

/// A plain `.npy` of points: 2 × 3 `<f8` in Fortran order.
fn npy_points() -> &'static [u8] {
    static FILE: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    FILE.get_or_init(|| {
        let body: Vec<u8> = (0..6).flat_map(|k| (k as f64).to_le_bytes()).collect();
        npy(
            "{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }\n",
            &body,
        )
    })
}

/// A record array of 2 points: a float h, a big-endian id, padding, text and a 3-vector `pos`.
fn npy_records() -> &'static [u8] {
    static FILE: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    FILE.get_or_init(|| {
        let header = "{'descr': [('h', '<f8'), ('id', '>i4'), ('', '|V3'), ('tag', '<U2'), ('pos', '<f4', (3,))], 'fortran_order': False, 'shape': (2,), }\n";
        npy(header, &[1u8; 70])
    })
}

/// A mutation of `valid`: bytes replaced, removed or inserted at random places.
fn mutated(valid: &'static str) -> impl Strategy<Value = Vec<u8>> {
    mutated_bytes(valid.as_bytes())
}

/// [`mutated`] for bytes that need not be text.
fn mutated_bytes(valid: &'static [u8]) -> impl Strategy<Value = Vec<u8>> {
    let length = valid.len();
    proptest::collection::vec((0..length.max(1), any::<u8>(), 0..3u8), 1..8).prop_map(
        move |edits| {
            let mut bytes = valid.to_vec();
            for (at, byte, kind) in edits {
                let at = at.min(bytes.len());
                match kind {
                    0 if at < bytes.len() => bytes[at] = byte,
                    1 if at < bytes.len() => {
                        bytes.remove(at);
                    }
                    _ => bytes.insert(at, byte),
                }
            }
            bytes
        },
    )
}

/// The NumPy-written gzip fixture of pairs (scripts/npy-fixtures.py).
const GZIP: &[u8] = include_bytes!("fixtures/npy/pairs-unordered.csv.gz");

fn every_reader(bytes: &[u8]) {
    for format in [
        PointFormat::Csv,
        PointFormat::Vtk,
        PointFormat::Ply,
        PointFormat::Xyz,
        PointFormat::LammpsDump,
        PointFormat::LammpsData,
    ] {
        let _ = parse_points(bytes, format, "fuzz");
    }
    let text = String::from_utf8_lossy(bytes);
    let _ = parse_lammps_pairs(&text, 3, Some(&[1, 2, 3]), "fuzz");
    let _ = Config::parse(&text, "fuzz");
    let _ = neighbench::io::parse_json::<RunResults>(&text, "fuzz");
    let _ = parse_pairs_csv(&text, 3, "fuzz");
    let _ = parse_csr_json(&text, 3, "fuzz");
    let _ = neighbench::io::gunzip(bytes, "fuzz");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..256)) {
        every_reader(&bytes);
    }

    #[test]
    fn mutated_point_files_never_panic(
        csv in mutated(CSV),
        vtk in mutated(VTK),
        ply in mutated(PLY),
        xyz in mutated(XYZ),
        lammps in mutated(LAMMPS),
        local in mutated(LAMMPS_LOCAL),
        data in mutated(LAMMPS_DATA),
    ) {
        let _ = parse_points(&csv, PointFormat::Csv, "fuzz.csv");
        let _ = parse_points(&vtk, PointFormat::Vtk, "fuzz.vtk");
        let _ = parse_points(&ply, PointFormat::Ply, "fuzz.ply");
        let _ = parse_points(&xyz, PointFormat::Xyz, "fuzz.xyz");
        let _ = parse_points(&lammps, PointFormat::LammpsDump, "fuzz.lammpstrj");
        let _ = parse_points(&data, PointFormat::LammpsData, "fuzz.data");
        let _ = parse_lammps_pairs(&String::from_utf8_lossy(&local), 3, Some(&[1, 2, 3]), "fuzz");
    }

    #[test]
    fn mutated_gzip_never_panics(gzip in mutated_bytes(GZIP)) {
        if let Ok(text) = neighbench::io::gunzip(&gzip, "fuzz.csv.gz") {
            let _ = parse_pairs_csv(&String::from_utf8_lossy(&text), 3, "fuzz.csv.gz");
        }
    }

    #[test]
    fn mutated_numpy_arrays_never_panic(
        plain in mutated_bytes(npy_points()),
        records in mutated_bytes(npy_records()),
    ) {
        for bytes in [&plain, &records] {
            let _ = parse_points(bytes, PointFormat::Npy, "fuzz.npy");
            let _ = neighbench::verify::parse_pairs_npy(bytes, 3, "fuzz.npy");
        }
    }

    #[test]
    fn mutated_configs_and_lists_never_panic(
        config in mutated(CONFIG),
        pairs in mutated(PAIRS),
        csr in mutated(CSR),
    ) {
        if let Ok(config) = Config::parse(&String::from_utf8_lossy(&config), "fuzz.json") {
            // What parses also builds, or is refused: never a panic.
            for particles in config.particle_counts() {
                let _ = neighbench::scene::Scene::from_config(&config.with_particles(particles), "fuzz.json");
            }
        }
        let _ = parse_pairs_csv(&String::from_utf8_lossy(&pairs), 3, "fuzz.csv");
        let _ = parse_csr_json(&String::from_utf8_lossy(&csr), 3, "fuzz.json");
    }
}

#[test]
fn the_valid_inputs_the_mutations_start_from_are_valid() {
    let pairs = neighbench::io::gunzip(GZIP, "v").unwrap();
    assert_eq!(
        parse_pairs_csv(&String::from_utf8(pairs).unwrap(), 300, "v")
            .unwrap()
            .lists
            .pairs(),
        650
    );
    assert_eq!(
        parse_points(CSV.as_bytes(), PointFormat::Csv, "v")
            .unwrap()
            .len(),
        3
    );
    assert_eq!(
        parse_points(VTK.as_bytes(), PointFormat::Vtk, "v")
            .unwrap()
            .len(),
        3
    );
    assert_eq!(
        parse_points(PLY.as_bytes(), PointFormat::Ply, "v")
            .unwrap()
            .len(),
        2
    );
    assert_eq!(
        parse_points(XYZ.as_bytes(), PointFormat::Xyz, "v").unwrap(),
        [[0.5, 0.5, 0.5], [0.25, 0.0, 1e-3]]
    );
    // Atom 1 first; scaled through the tilted box from (0, 0, 0).
    assert_eq!(
        parse_points(LAMMPS.as_bytes(), PointFormat::LammpsDump, "v").unwrap(),
        [[-0.5, 3.5, 10.0], [5.5, 5.5, 5.0]]
    );
    assert_eq!(
        parse_points(LAMMPS_DATA.as_bytes(), PointFormat::LammpsData, "v").unwrap(),
        [[0.4, 0.5, 0.6], [0.1, 0.2, 0.3]]
    );
    assert_eq!(
        parse_lammps_pairs(LAMMPS_LOCAL, 3, Some(&[1, 2, 3]), "v")
            .unwrap()
            .lists
            .pairs(),
        4
    );
    assert_eq!(
        parse_points(npy_points(), PointFormat::Npy, "v").unwrap(),
        [[0.0, 2.0, 4.0], [1.0, 3.0, 5.0]]
    );
    assert_eq!(
        parse_points(npy_records(), PointFormat::Npy, "v")
            .unwrap()
            .len(),
        2
    );
    Config::parse(CONFIG, "v").unwrap();
    parse_pairs_csv(PAIRS, 3, "v").unwrap();
    parse_csr_json(CSR, 3, "v").unwrap();
}
