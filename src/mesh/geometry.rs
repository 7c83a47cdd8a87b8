//! Geometry images (Gu, Gortler & Hoppe 2002): a mesh stored as a rows × columns grid of
//! vertices in which every 2×2 block is two triangles, the layout that gives the paper's
//! reduction a spatially coherent first level (Section 4). Loaded from a small JSON file or
//! generated (sphere, cylinder, box, tilted ramp); closed shapes are built from a latitude ×
//! longitude grid whose first and last rows collapse to points, so they have no holes.

use std::f64::consts::PI;
use std::path::Path;

use serde::Deserialize;

use crate::error::InputError;

/// A grid of vertices; block `(r, c)` is the triangles `(r,c) (r+1,c) (r+1,c+1)` and
/// `(r,c) (r+1,c+1) (r,c+1)`.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryImage {
    /// Vertex rows.
    pub rows: usize,
    /// Vertex columns.
    pub columns: usize,
    /// Vertices, row-major, in the mesh's own frame (m).
    pub vertices: Vec<[f32; 3]>,
}

/// The file format: `{"rows": R, "columns": C, "vertices": [[x, y, z], …]}`, row-major.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GeometryImageFile {
    rows: usize,
    columns: usize,
    vertices: Vec<[f32; 3]>,
}

impl GeometryImage {
    /// Checks sizes and values; `source` names the file in errors.
    pub fn new(
        rows: usize,
        columns: usize,
        vertices: Vec<[f32; 3]>,
        source: &str,
    ) -> Result<Self, InputError> {
        if !(2..=4097).contains(&rows) || !(2..=4097).contains(&columns) {
            return Err(InputError::new(
                source,
                "rows, columns",
                format!("must each be between 2 and 4097, got {rows} × {columns}"),
            ));
        }
        if vertices.len() != rows * columns {
            return Err(InputError::new(
                source,
                "vertices",
                format!(
                    "must hold rows × columns = {} vertices, got {}",
                    rows * columns,
                    vertices.len()
                ),
            ));
        }
        if let Some(k) = vertices
            .iter()
            .position(|v| v.iter().any(|x| !x.is_finite()))
        {
            return Err(InputError::new(
                source,
                format!("vertices[{k}]"),
                "must be finite",
            ));
        }
        Ok(Self {
            rows,
            columns,
            vertices,
        })
    }

    /// Reads a geometry-image JSON file.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let source = path.display().to_string();
        let file: GeometryImageFile = crate::io::read_json_object_file(path)?;
        Self::new(file.rows, file.columns, file.vertices, &source)
    }

    /// Blocks (two triangles each): `(rows − 1) × (columns − 1)`.
    pub fn blocks(&self) -> usize {
        (self.rows - 1) * (self.columns - 1)
    }

    /// The two triangles of block `(row, column)`, with the vertices taken from `vertices`
    /// (this image's own, or the same grid moved into the world).
    pub fn triangles(
        &self,
        vertices: &[[f32; 3]],
        row: usize,
        column: usize,
    ) -> [[[f32; 3]; 3]; 2] {
        let corner = |r: usize, c: usize| vertices[r * self.columns + c];
        let (a, b) = (corner(row, column), corner(row + 1, column));
        let (c, d) = (corner(row + 1, column + 1), corner(row, column + 1));
        [[a, b, c], [a, c, d]]
    }

    fn latitude_longitude(resolution: usize, point: impl Fn(f64, f64) -> [f64; 3]) -> Self {
        let rows = resolution.max(2) + 1;
        let columns = 2 * resolution.max(2) + 1;
        let mut vertices = Vec::with_capacity(rows * columns);
        for r in 0..rows {
            let latitude = -PI / 2.0 + PI * r as f64 / (rows - 1) as f64;
            for c in 0..columns {
                let longitude = 2.0 * PI * (c % (columns - 1)) as f64 / (columns - 1) as f64;
                vertices.push(point(latitude, longitude).map(|x| x as f32));
            }
        }
        Self {
            rows,
            columns,
            vertices,
        }
    }

    /// A closed sphere of `radius` about the origin, `resolution` rows of latitude.
    pub fn sphere(radius: f32, resolution: usize) -> Self {
        let r = radius as f64;
        Self::latitude_longitude(resolution, |lat, lon| {
            [
                r * lat.cos() * lon.cos(),
                r * lat.sin(),
                r * lat.cos() * lon.sin(),
            ]
        })
    }

    /// A closed box of half-sizes `half` about the origin: the sphere grid pushed out onto the
    /// box (each direction scaled until it meets the box's surface).
    pub fn cuboid(half: [f32; 3], resolution: usize) -> Self {
        let h = half.map(|x| x as f64);
        Self::latitude_longitude(resolution, |lat, lon| {
            let d = [lat.cos() * lon.cos(), lat.sin(), lat.cos() * lon.sin()];
            let scale = (0..3)
                .map(|k| d[k].abs() / h[k])
                .fold(0.0f64, f64::max)
                .max(1e-12);
            d.map(|x| x / scale)
        })
    }

    /// A closed cylinder of `radius` and `height` along y about the origin, with its caps.
    pub fn cylinder(radius: f32, height: f32, resolution: usize) -> Self {
        let (r, half) = (radius as f64, height as f64 / 2.0);
        let rows = resolution.max(2) + 3;
        let columns = 2 * resolution.max(2) + 1;
        let mut vertices = Vec::with_capacity(rows * columns);
        for row in 0..rows {
            for c in 0..columns {
                let angle = 2.0 * PI * (c % (columns - 1)) as f64 / (columns - 1) as f64;
                let (x, z) = (angle.cos(), angle.sin());
                let p = if row == 0 {
                    [0.0, -half, 0.0]
                } else if row == rows - 1 {
                    [0.0, half, 0.0]
                } else {
                    let y = -half + 2.0 * half * (row - 1) as f64 / (rows - 3) as f64;
                    [r * x, y, r * z]
                };
                vertices.push(p.map(|x| x as f32));
            }
        }
        Self {
            rows,
            columns,
            vertices,
        }
    }

    /// An open flat ramp of `width` (along z) and `length` (along x), tilted by `angle`
    /// radians about z, centred on the origin.
    pub fn ramp(length: f32, width: f32, angle: f32, resolution: usize) -> Self {
        let n = resolution.max(1) + 1;
        let (cos, sin) = (angle.cos(), angle.sin());
        let mut vertices = Vec::with_capacity(n * n);
        for r in 0..n {
            for c in 0..n {
                let u = (c as f32 / (n - 1) as f32 - 0.5) * length;
                let w = (r as f32 / (n - 1) as f32 - 0.5) * width;
                vertices.push([u * cos, u * sin, w]);
            }
        }
        Self {
            rows: n,
            columns: n,
            vertices,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_shapes_have_their_sizes() {
        let sphere = GeometryImage::sphere(0.5, 8);
        assert!(
            sphere
                .vertices
                .iter()
                .all(|v| ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() - 0.5).abs() < 1e-5)
        );
        let cuboid = GeometryImage::cuboid([0.1, 0.2, 0.3], 8);
        for v in &cuboid.vertices {
            let on_face = (0..3)
                .map(|k| v[k].abs() / [0.1, 0.2, 0.3][k])
                .fold(0.0f32, f32::max);
            assert!((on_face - 1.0).abs() < 1e-5, "{v:?}");
        }
        assert_eq!(GeometryImage::cylinder(0.1, 0.4, 6).rows, 9);
        assert!(GeometryImage::new(2, 2, vec![[0.0; 3]; 3], "f").is_err());
    }
}
