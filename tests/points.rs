//! Point files beyond CSV: legacy VTK and PLY, ASCII and binary. Files from other writers (hand
//! written below and in `tests/fixtures/points/`), a round trip of neighbench's own VTK
//! output, and truncated or corrupt files, each refused with the line or byte offset.

use std::path::Path;

use neighbench::lattice::Lattice;
use neighbench::points::{PointFormat, parse_points, read_points, read_points_and_ids};
use neighbench::sph::ParticleState;

fn fixture(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/points")
        .join(name)
}

const CUBE: [[f64; 3]; 8] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
    [0.0, 1.0, 1.0],
];

#[test]
fn a_paraview_unstructured_grid_reads_its_points() {
    assert_eq!(read_points(&fixture("paraview-cube.vtk")).unwrap(), CUBE);
}

#[test]
fn a_meshlab_ply_reads_its_vertices() {
    let points = read_points(&fixture("meshlab-tetra.ply")).unwrap();
    assert_eq!(
        points,
        [
            [0.0, 0.0, 0.0],
            [0.5, 0.0, 0.0],
            [0.0, 0.25, 0.0],
            [0.0, 0.0, 0.125]
        ]
    );
}

/// A binary legacy VTK poly-data file of `points`, as VTK writes it: big-endian floats.
fn binary_vtk(points: &[[f64; 3]], double: bool) -> Vec<u8> {
    let kind = if double { "double" } else { "float" };
    let mut bytes = format!(
        "# vtk DataFile Version 3.0\nwritten by hand\nBINARY\nDATASET POLYDATA\nPOINTS {} {kind}\n",
        points.len()
    )
    .into_bytes();
    for p in points {
        for &v in p {
            if double {
                bytes.extend_from_slice(&v.to_be_bytes());
            } else {
                bytes.extend_from_slice(&(v as f32).to_be_bytes());
            }
        }
    }
    bytes.extend_from_slice(
        format!("\nVERTICES {} {}\n", points.len(), 2 * points.len()).as_bytes(),
    );
    bytes
}

/// A binary PLY file: a `camera` element with a list before the vertices (skipped), then
/// vertices with a colour between the coordinates, in `order`.
fn binary_ply(points: &[[f64; 3]], little_endian: bool) -> Vec<u8> {
    let format = if little_endian {
        "binary_little_endian"
    } else {
        "binary_big_endian"
    };
    let mut bytes = format!(
        "ply\nformat {format} 1.0\ncomment written by hand\nelement camera 1\nproperty list uchar float view\nelement vertex {}\nproperty double x\nproperty uchar intensity\nproperty float y\nproperty float z\nend_header\n",
        points.len()
    )
    .into_bytes();
    let f32_bytes = |v: f32| {
        if little_endian {
            v.to_le_bytes()
        } else {
            v.to_be_bytes()
        }
    };
    bytes.push(2);
    bytes.extend_from_slice(&f32_bytes(1.5));
    bytes.extend_from_slice(&f32_bytes(-1.5));
    for p in points {
        bytes.extend_from_slice(&if little_endian {
            p[0].to_le_bytes()
        } else {
            p[0].to_be_bytes()
        });
        bytes.push(200);
        bytes.extend_from_slice(&f32_bytes(p[1] as f32));
        bytes.extend_from_slice(&f32_bytes(p[2] as f32));
    }
    bytes
}

#[test]
fn binary_vtk_and_ply_read_back_what_was_written() {
    let points: Vec<[f64; 3]> = (0..50)
        .map(|i| [i as f64 * 0.25, -(i as f64) * 0.5, 3.0 + i as f64])
        .collect();
    for double in [false, true] {
        let read = parse_points(&binary_vtk(&points, double), PointFormat::Vtk, "b.vtk").unwrap();
        assert_eq!(read, points, "double = {double}");
    }
    for little_endian in [true, false] {
        let read = parse_points(
            &binary_ply(&points, little_endian),
            PointFormat::Ply,
            "b.ply",
        )
        .unwrap();
        assert_eq!(read, points, "little endian = {little_endian}");
    }
}

#[test]
fn neighbench_vtk_output_round_trips() {
    let lattice = Lattice::for_support_radius(0.05).unwrap();
    let positions: Vec<[f32; 3]> = (0..300)
        .map(|i| lattice.snap_point([(i % 7) as f32 * 0.013, (i / 7) as f32 * 0.011, 0.2]))
        .collect();
    let state = ParticleState {
        velocities: vec![[0.5, 0.0, -0.25]; positions.len()],
        positions,
        lattice,
    };
    let folder = Path::new(env!("CARGO_TARGET_TMPDIR")).join("points");
    let path = folder.join("state.vtk");
    let scene = neighbench::config::Config::parse(
        r#"{"scene": {"kind": "uniform_box", "particles": 10, "size": [1, 1, 1]}, "steps": 1}"#,
        "t",
    )
    .unwrap();
    let parameters = neighbench::scene::Scene::from_config(&scene, "t")
        .unwrap()
        .parameters;
    let density = vec![1000.0; state.len()];
    neighbench::vtk::write_state(&path, &state, &density, &parameters).unwrap();
    let read = read_points(&path).unwrap();
    let expected: Vec<[f64; 3]> = state
        .positions
        .iter()
        .map(|&p| lattice.to_world(p))
        .collect();
    assert_eq!(read, expected);
}

#[test]
fn the_format_comes_from_the_extension_or_the_first_bytes() {
    let vtk = binary_vtk(&CUBE, false);
    assert_eq!(PointFormat::of(Path::new("cloud"), &vtk), PointFormat::Vtk);
    assert_eq!(
        PointFormat::of(Path::new("cloud.PLY"), b"x,y,z"),
        PointFormat::Ply
    );
    assert_eq!(
        PointFormat::of(Path::new("cloud.txt"), b"x,y,z\n"),
        PointFormat::Csv
    );
}

/// The error of parsing `bytes` in `format`: its field (line or byte) and message.
fn refusal(bytes: &[u8], format: PointFormat) -> (String, String) {
    let error = parse_points(bytes, format, "bad").unwrap_err();
    assert_eq!(error.source, "bad");
    (error.field, error.message)
}

#[test]
fn truncated_and_corrupt_files_are_refused_with_their_position() {
    let points: Vec<[f64; 3]> = (0..10).map(|i| [i as f64, 0.0, 1.0]).collect();

    // Binary VTK cut inside the points: the byte where it ends.
    let vtk = binary_vtk(&points, false);
    let header = vtk.iter().position(|&b| b == b'P').unwrap();
    let body = header + "POINTS 10 float\n".len();
    let (field, message) = refusal(&vtk[..body + 50], PointFormat::Vtk);
    assert_eq!(field, format!("byte {}", body + 50), "{message}");
    assert!(message.contains("120 bytes"), "{message}");

    // ASCII VTK with a word among the numbers, and one that ends early.
    let ascii = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 3 double\n0 0 0\n1 one 1\n2 2 2\n";
    let (field, message) = refusal(ascii.as_bytes(), PointFormat::Vtk);
    assert_eq!(field, "line 7", "{message}");
    assert!(message.contains("`one`"), "{message}");
    let short =
        "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 3 double\n0 0 0\n1 1\n";
    assert_eq!(refusal(short.as_bytes(), PointFormat::Vtk).0, "line 7");
    let nan = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 1 float\nnan 0 0\n";
    assert!(
        refusal(nan.as_bytes(), PointFormat::Vtk)
            .1
            .contains("finite")
    );

    // Headers: not VTK, no ASCII/BINARY, a dataset without points, a bad point type.
    assert_eq!(refusal(b"# vtk\n", PointFormat::Vtk).0, "line 1");
    let form = "# vtk DataFile Version 3.0\nt\nTEXT\n";
    assert_eq!(refusal(form.as_bytes(), PointFormat::Vtk).0, "line 3");
    let image = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n";
    assert_eq!(refusal(image.as_bytes(), PointFormat::Vtk).0, "line 4");
    let ints = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 1 int\n0 0 0\n";
    assert_eq!(refusal(ints.as_bytes(), PointFormat::Vtk).0, "line 5");

    // Binary PLY cut inside a vertex: the byte of the missing value.
    let ply = binary_ply(&points, true);
    let (field, message) = refusal(&ply[..ply.len() - 3], PointFormat::Ply);
    assert_eq!(field, format!("byte {}", ply.len() - 4), "{message}");
    assert!(message.contains("vertex 9"), "{message}");

    // PLY headers: no magic, no end, no vertex, no z, an unknown type.
    assert_eq!(refusal(b"plx\n", PointFormat::Ply).0, "line 1");
    let open = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n";
    assert_eq!(refusal(open.as_bytes(), PointFormat::Ply).0, "line 4");
    let faces = "ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int v\nend_header\n";
    assert!(
        refusal(faces.as_bytes(), PointFormat::Ply)
            .1
            .contains("vertex")
    );
    let flat = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n";
    assert!(refusal(flat.as_bytes(), PointFormat::Ply).1.contains("`z`"));
    let typed = "ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n";
    assert_eq!(refusal(typed.as_bytes(), PointFormat::Ply).0, "line 4");

    // ASCII PLY with a corrupt value: its line.
    let text = std::fs::read_to_string(fixture("meshlab-tetra.ply")).unwrap();
    let corrupt = text.replace("0.5 0 0 1 0 0", "0.5 0 zero 1 0 0");
    let (field, message) = refusal(corrupt.as_bytes(), PointFormat::Ply);
    assert_eq!(field, "line 19", "{message}");
    assert!(message.contains("z of vertex 1"), "{message}");
}

#[test]
fn ply_is_read_one_instance_a_line_and_counts_the_body_cannot_hold_are_refused() {
    let header = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    let ok = format!("{header}0 0 0\n\n1 1 1\n");
    assert_eq!(
        parse_points(ok.as_bytes(), PointFormat::Ply, "p").unwrap(),
        [[0.0; 3], [1.0; 3]]
    );
    // One value too many on line 8 would have shifted every later vertex.
    let long = format!("{header}0 0 0 7\n1 1 1\n");
    let (field, message) = refusal(long.as_bytes(), PointFormat::Ply);
    assert_eq!(field, "line 8", "{message}");
    assert!(message.contains("1 more values"), "{message}");
    // One too few would have taken the next line's first value.
    let short = format!("{header}0 0\n1 1 1\n");
    let (field, message) = refusal(short.as_bytes(), PointFormat::Ply);
    assert_eq!(field, "line 8", "{message}");
    assert!(message.contains("too few values"), "{message}");

    // A count of 2^64 - 1 for an element with no properties takes no time: it takes no line.
    let empty = "ply\nformat ascii 1.0\nelement nothing 18446744073709551615\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n2 3 4\n";
    assert_eq!(
        parse_points(empty.as_bytes(), PointFormat::Ply, "p").unwrap(),
        [[2.0, 3.0, 4.0]]
    );
    // A count the body cannot hold is a corrupt header, refused before reading.
    let many = "ply\nformat binary_little_endian 1.0\nelement face 18446744073709551615\nproperty list uchar int v\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    let (field, message) = refusal(many.as_bytes(), PointFormat::Ply);
    assert_eq!(field, "header", "{message}");
    assert!(message.contains("`face`"), "{message}");
    // A list length must be a whole-number type: a float one would be read as anything.
    let float_count = "ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list float int v\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    let (field, message) = refusal(float_count.as_bytes(), PointFormat::Ply);
    assert_eq!(field, "line 4", "{message}");
    assert!(message.contains("integer type"), "{message}");
}

#[test]
fn vtk_field_data_before_the_points_is_skipped() {
    // As VTK's legacy writer puts a dataset's field data (a time and a cycle) before POINTS.
    let ascii = "# vtk DataFile Version 5.1\nvtk output\nASCII\nDATASET POLYDATA\nFIELD FieldData 2\nTIME 1 1 double\n0.25\nCYCLE 1 2 int\n3 4\n\nPOINTS 2 float\n0 0 0 1 2 3\n";
    assert_eq!(
        parse_points(ascii.as_bytes(), PointFormat::Vtk, "f").unwrap(),
        [[0.0; 3], [1.0, 2.0, 3.0]]
    );
    let mut binary = b"# vtk DataFile Version 5.1\nvtk output\nBINARY\nDATASET POLYDATA\nFIELD FieldData 1\nTIME 1 1 double\n".to_vec();
    binary.extend_from_slice(&0.25f64.to_be_bytes());
    binary.extend_from_slice(b"\nPOINTS 2 float\n");
    for value in [0.0f32, 0.0, 0.0, 1.0, 2.0, 3.0] {
        binary.extend_from_slice(&value.to_be_bytes());
    }
    binary.push(b'\n');
    assert_eq!(
        parse_points(&binary, PointFormat::Vtk, "f").unwrap(),
        [[0.0; 3], [1.0, 2.0, 3.0]]
    );
    // A FIELD block that the file cannot hold is refused, not read past.
    let cut = "# vtk DataFile Version 5.1\nvtk output\nASCII\nDATASET POLYDATA\nFIELD FieldData 1\nTIME 1 4 double\n0.25\n";
    let (_, message) = refusal(cut.as_bytes(), PointFormat::Vtk);
    assert!(message.contains("FIELD"), "{message}");
}

#[test]
fn formats_that_are_not_read_are_refused_by_name() {
    let folder = Path::new(env!("CARGO_TARGET_TMPDIR")).join("unsupported-points");
    std::fs::create_dir_all(&folder).unwrap();
    for (name, bytes, says) in [
        (
            "cloud.vtu",
            &b"<?xml version=\"1.0\"?><VTKFile/>"[..],
            "no <Piece>",
        ),
        (
            "cloud.pvtu",
            &b"<?xml version=\"1.0\"?>"[..],
            "index of XML VTK",
        ),
        ("cloud.h5", &b"\x89HDF\r\n"[..], "HDF5"),
        // A .npz is read; a broken one says where.
        (
            "cloud.npz",
            &b"PK\x03\x04"[..],
            "zip entry header is cut off",
        ),
    ] {
        let path = folder.join(name);
        std::fs::write(&path, bytes).unwrap();
        let error = read_points(&path).unwrap_err();
        assert!(error.message.contains(says), "{name}: {error}");
    }
}

/// XML VTK files written by VTK 9's own writers (`scripts/vtk-xml-fixtures.py`): ASCII,
/// inline base64, appended raw and appended base64; f32 and f64; little and big endian; UInt32
/// and UInt64 headers; uncompressed and zlib in one block or several; `.vtu` and `.vtp`, one
/// piece and three. Each holds the 300 points of
/// `points.csv`, exactly (f32 files: the points rounded to f32), beside a velocity array.
#[test]
fn xml_vtk_files_written_by_vtk_read_back_exactly() {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/vtk-xml");
    let expected = read_points(&folder.join("points.csv")).unwrap();
    assert_eq!(expected.len(), 300);
    let as_f32: Vec<[f64; 3]> = expected
        .iter()
        .map(|p| p.map(|v| v as f32 as f64))
        .collect();
    for (name, points, pieces) in [
        ("ascii-f64.vtu", &expected, 1),
        ("binary-f32.vtu", &as_f32, 1),
        ("binary-f64-header64-big-endian.vtu", &expected, 1),
        ("appended-raw-f64.vtu", &expected, 1),
        ("appended-base64-f32.vtu", &as_f32, 1),
        ("appended-raw-f32.vtp", &as_f32, 1),
        ("ascii-f64-three-pieces.vtp", &expected, 3),
        // zlib, the default of ParaView and VTK's writers: one block, and blocks of 1000,
        // 2400 and 512 uncompressed bytes (the last one shorter), inline and appended.
        ("zlib.vtu", &expected, 1),
        ("zlib-appended-raw-f32-blocks.vtu", &as_f32, 1),
        (
            "zlib-appended-base64-f64-header64-big-endian-blocks.vtp",
            &expected,
            1,
        ),
        ("zlib-binary-f64-three-pieces-blocks.vtu", &expected, 3),
    ] {
        let read = read_points(&folder.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(read, points.repeat(pieces), "{name}");
    }
    let compressed = read_points(&folder.join("lz4.vtu")).unwrap_err();
    assert_eq!(compressed.field, "compressor", "{compressed}");
    assert!(
        compressed.message.contains("vtkLZ4DataCompressor")
            && compressed.message.contains("only zlib"),
        "{compressed}"
    );
}

#[test]
fn broken_xml_vtk_is_refused_naming_what_is_wrong() {
    let piece = |array: &str| {
        format!(
            "<?xml version=\"1.0\"?><VTKFile type=\"PolyData\" byte_order=\"LittleEndian\"><PolyData><Piece NumberOfPoints=\"2\"><Points>{array}</Points></Piece></PolyData></VTKFile>"
        )
    };
    let cases = [
        (
            piece(
                r#"<DataArray type="Float64" NumberOfComponents="3" format="ascii">0 0 0 1 1</DataArray>"#,
            ),
            "holds 5 values",
        ),
        (
            piece(
                r#"<DataArray type="Float64" NumberOfComponents="2" format="ascii">0 0 0 1</DataArray>"#,
            ),
            "2 components",
        ),
        (
            piece(
                r#"<DataArray type="Float64" NumberOfComponents="3" format="binary">AAAA*AAA</DataArray>"#,
            ),
            "not base64",
        ),
        (
            piece(
                r#"<DataArray type="Float64" NumberOfComponents="3" format="appended" offset="0"/>"#,
            ),
            "no <AppendedData>",
        ),
        (
            piece(
                r#"<DataArray type="String" NumberOfComponents="3" format="ascii">a</DataArray>"#,
            ),
            "not a coordinate type",
        ),
    ];
    for (text, says) in cases {
        let error = parse_points(text.as_bytes(), PointFormat::VtkXml, "f").unwrap_err();
        assert!(error.message.contains(says), "{text}: {error}");
        assert!(error.field.starts_with("Piece 0"), "{error}");
    }
    // zlib blocks appended raw: the header (blocks, block size, last size, compressed sizes),
    // then the streams.
    let zlib = |header: [u32; 3], streams: &[Vec<u8>]| {
        let mut bytes = b"<?xml version=\"1.0\"?><VTKFile type=\"PolyData\" byte_order=\"LittleEndian\" compressor=\"vtkZLibDataCompressor\"><PolyData><Piece NumberOfPoints=\"2\"><Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"appended\" offset=\"0\"/></Points></Piece></PolyData><AppendedData encoding=\"raw\">_"
        .to_vec();
        let sizes = streams.iter().map(|stream| stream.len() as u32);
        for word in header.into_iter().chain(sizes) {
            bytes.extend_from_slice(&word.to_le_bytes());
        }
        for stream in streams {
            bytes.extend_from_slice(stream);
        }
        bytes.extend_from_slice(b"</AppendedData></VTKFile>");
        bytes
    };
    let points: Vec<u8> = [0.0f64, 0.0, 0.0, 1.0, 2.0, 3.0]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let deflate = |bytes: &[u8]| miniz_oxide::deflate::compress_to_vec_zlib(bytes, 6);
    let good = zlib(
        [2, 32, 16],
        &[deflate(&points[..32]), deflate(&points[32..])],
    );
    assert_eq!(
        parse_points(&good, PointFormat::VtkXml, "f").unwrap(),
        [[0.0; 3], [1.0, 2.0, 3.0]]
    );
    let broken = [
        (
            zlib([1, 24, 0], &[deflate(&points[..24])]),
            "declares 24 bytes in 1 zlib blocks; the points need 48",
        ),
        (
            zlib([1, 48, 0], &[b"not a zlib stream".to_vec()]),
            "zlib block 0 does not inflate",
        ),
        (
            // A count of blocks no file holds: refused, not an overflow.
            zlib([u32::MAX, 48, 0], &[deflate(&points)]),
            "declares 4294967295 zlib blocks, more than its header holds",
        ),
        (
            zlib(
                [2, 32, 16],
                &[deflate(&points[..30]), deflate(&points[32..])],
            ),
            "zlib block 0 inflates to 30 bytes, not the 32",
        ),
    ];
    for (bytes, says) in broken {
        let error = parse_points(&bytes, PointFormat::VtkXml, "f").unwrap_err();
        assert!(error.message.contains(says), "{says}: {error}");
        assert!(error.field.starts_with("Piece 0"), "{error}");
    }
    let ok = piece(
        r#"<DataArray type="Float32" NumberOfComponents="3" format="ascii">0 0 0 1 2 3</DataArray>"#,
    );
    assert_eq!(
        parse_points(ok.as_bytes(), PointFormat::VtkXml, "f").unwrap(),
        [[0.0; 3], [1.0, 2.0, 3.0]]
    );
}

/// Whether `read` holds the points of `expected`, each coordinate within `tolerance`.
fn assert_close(read: &[[f64; 3]], expected: &[[f64; 3]], tolerance: f64) {
    assert_eq!(read.len(), expected.len());
    for (k, (read, exact)) in read.iter().zip(expected).enumerate() {
        for axis in 0..3 {
            let error = (read[axis] - exact[axis]).abs();
            assert!(error <= tolerance, "point {k}: {read:?} against {exact:?}");
        }
    }
}

/// The XYZ files ASE writes (`scripts/xyz-fixtures.py`): the plain one (15 decimals) and the
/// extended one (8 decimals, velocities beside the positions, a periodic cell in its comment)
/// read the CSV's points within their rounding, and a trajectory of two frames is refused at
/// the second.
#[test]
fn ase_written_xyz_files_read_their_positions_and_a_trajectory_is_refused() {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/xyz");
    let expected = read_points(&folder.join("points.csv")).unwrap();
    assert_eq!(expected.len(), 200);
    assert_close(
        &read_points(&folder.join("plain.xyz")).unwrap(),
        &expected,
        1e-14,
    );
    let extended = read_points(&folder.join("extended.xyz")).unwrap();
    assert_close(&extended, &expected, 5e-9);
    let error = read_points(&folder.join("trajectory.xyz")).unwrap_err();
    assert_eq!(error.field, "line 203", "{error}");
    assert!(error.message.contains("second frame"), "{error}");
    // An XYZ file has no magic bytes: it is known by its extension, and as CSV it is refused.
    let bytes = std::fs::read(folder.join("plain.xyz")).unwrap();
    assert!(parse_points(&bytes, PointFormat::Csv, "p.txt").is_err());
    assert_eq!(
        PointFormat::of(Path::new("a.extxyz"), &bytes),
        PointFormat::Xyz
    );
}

/// The dumps LAMMPS writes (`scripts/lammps-fixtures.py`), in its own order of atoms: read in
/// atom-id order, with their ids; `dump atom`'s scaled positions map through the box onto the
/// same points, in an orthogonal box and a tilted one; the default format's 6 digits read
/// within their rounding; a trajectory and a dump local are refused by what they are.
#[test]
fn lammps_dumps_read_in_atom_id_order_in_either_box() {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/lammps");
    let path = folder.join("atoms.dump");
    let text = std::fs::read_to_string(&path).unwrap();
    // The file's own order is not the ids' (LAMMPS sorts atoms in space).
    let first_id: u64 = text
        .lines()
        .nth(9)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert_ne!(first_id, 1);
    let read = read_points_and_ids(&path).unwrap();
    // BOX BOUNDS pp pp pp, 0 to 10 along each axis.
    assert_eq!(read.periodic_box, Some([10.0; 3]));
    let (points, ids) = (read.points, read.atom_ids);
    assert_eq!(ids, Some((1..=400).collect::<Vec<u64>>()));
    // Atom 1's row, wherever it lies, is point 0.
    let row = text
        .lines()
        .skip(9)
        .find(|line| line.starts_with("1 "))
        .unwrap();
    let values: Vec<f64> = row
        .split_whitespace()
        .skip(2)
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(points[0], [values[0], values[1], values[2]]);
    assert_close(
        &read_points(&folder.join("scaled.dump")).unwrap(),
        &points,
        1e-13,
    );
    assert_close(
        &read_points(&folder.join("atoms-default.dump")).unwrap(),
        &points,
        5e-5,
    );
    assert_close(
        &read_points(&folder.join("triclinic-scaled.dump")).unwrap(),
        &read_points(&folder.join("triclinic-positions.dump")).unwrap(),
        1e-13,
    );
    let error = read_points(&folder.join("trajectory.dump")).unwrap_err();
    assert_eq!(error.field, "line 410", "{error}");
    assert!(error.message.contains("trajectory"), "{error}");
    let error = read_points(&folder.join("pairs.dump")).unwrap_err();
    assert!(error.message.contains("dump local"), "{error}");
    // Known by its first line, whatever its name; as a named CSV it is not.
    assert_eq!(
        PointFormat::of(Path::new("dump.atoms.10"), text.as_bytes()),
        PointFormat::LammpsDump
    );
    assert!(parse_points(text.as_bytes(), PointFormat::Csv, "p.csv").is_err());
}

/// The data files LAMMPS's write_data writes (`scripts/lammps-fixtures.py`): atom styles
/// atomic (the 400 atoms of atoms.dump, velocities after them), full and sph, whose positions
/// lie in other columns, read the same points as the dumps of the same atoms, in atom-id order
/// with their ids; known by the first line whatever the name.
#[test]
fn lammps_data_files_read_their_atoms_in_id_order_in_every_style() {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/lammps");
    for (data, dump) in [
        ("atoms.data", "atoms.dump"),
        ("full.data", "full-positions.dump"),
        ("sph.data", "sph-positions.dump"),
    ] {
        let read = read_points_and_ids(&folder.join(data)).unwrap();
        let expected = read_points_and_ids(&folder.join(dump)).unwrap();
        assert_close(&read.points, &expected.points, 1e-13);
        assert_eq!(read.atom_ids, expected.atom_ids, "{data}");
        let text = std::fs::read(folder.join(data)).unwrap();
        assert_eq!(
            PointFormat::of(Path::new("restart.in"), &text),
            PointFormat::LammpsData,
            "{data}"
        );
    }
}
