//! Cell contour files: CSV with header `cell,x_um,y_um`, one closed polyline
//! per cell (the closing segment is implied: the last point is not a copy of
//! the first), points counter-clockwise in a y-up frame, cells numbered from
//! 0. The simulator writes these and the renderer reads them.

use crate::error::{Error, Result};
use std::path::Path;

/// One cell's closed outline, in µm.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CellContour {
    /// Cell index (0-based).
    pub cell: usize,
    /// Points (x, y) in µm, counter-clockwise, not repeating the first point.
    pub points_um: Vec<[f64; 2]>,
}

impl CellContour {
    /// Signed area (µm²) by the shoelace formula; positive when counter-clockwise.
    pub fn signed_area_um2(&self) -> f64 {
        shoelace(&self.points_um)
    }

    /// Perimeter (µm) of the closed polyline.
    pub(crate) fn perimeter_um(&self) -> f64 {
        let p = &self.points_um;
        (0..p.len())
            .map(|i| {
                let (a, b) = (p[i], p[(i + 1) % p.len()]);
                (b[0] - a[0]).hypot(b[1] - a[1])
            })
            .sum()
    }

    /// Reduced area 4πS/L² of the polyline.
    pub fn reduced_area(&self) -> f64 {
        let l = self.perimeter_um();
        4.0 * std::f64::consts::PI * self.signed_area_um2().abs() / (l * l)
    }
}

fn shoelace(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        * 0.5
}

/// Serialise contours to the CSV text format.
pub(crate) fn contours_to_csv(cells: &[CellContour]) -> String {
    let mut s = String::from("cell,x_um,y_um\n");
    for c in cells {
        for p in &c.points_um {
            s.push_str(&format!("{},{:.9},{:.9}\n", c.cell, p[0], p[1]));
        }
    }
    s
}

/// Write contours to `path` (whole or not at all).
pub fn write_contours(path: &Path, cells: &[CellContour]) -> Result<()> {
    super::atomic::write_text_atomic(path, &contours_to_csv(cells))
}

/// Read a contour file. Rows of one cell must be contiguous; every cell needs
/// at least 3 points and a non-zero area; clockwise outlines are reversed so
/// the result is always counter-clockwise.
pub fn read_contours(path: &Path) -> Result<Vec<CellContour>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_contours(&text).map_err(|(row, message)| Error::Input {
        path: path.to_path_buf(),
        row,
        message,
    })
}

/// Parse the CSV text; errors carry the 1-based data row.
/// Largest |coordinate| read (µm): a hundred cell diameters from the origin.
const MAX_COORD_UM: f64 = 1e3;
/// Most points per cell read (the crossing check is quadratic in them).
const MAX_POINTS_PER_CELL: usize = 10_000;

/// The first pair of non-adjacent segments of the closed polyline `p` that
/// cross or touch, by their starting points (a figure-8 outline).
fn self_crossing(p: &[[f64; 2]]) -> Option<(usize, usize)> {
    let n = p.len();
    let orient = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    let seg = |i: usize| (p[i], p[(i + 1) % n]);
    let boxes: Vec<[f64; 4]> = (0..n)
        .map(|i| {
            let (a, b) = seg(i);
            [
                a[0].min(b[0]),
                a[0].max(b[0]),
                a[1].min(b[1]),
                a[1].max(b[1]),
            ]
        })
        .collect();
    for i in 0..n {
        let (a, b) = seg(i);
        for j in i + 2..n {
            if i == 0 && j == n - 1 {
                continue; // the closing segment is adjacent to the first
            }
            let (bi, bj) = (&boxes[i], &boxes[j]);
            if bi[1] < bj[0] || bj[1] < bi[0] || bi[3] < bj[2] || bj[3] < bi[2] {
                continue;
            }
            let (c, d) = seg(j);
            let (o1, o2) = (orient(a, b, c), orient(a, b, d));
            let (o3, o4) = (orient(c, d, a), orient(c, d, b));
            if o1 * o2 <= 0.0 && o3 * o4 <= 0.0 && (o1 != 0.0 || o2 != 0.0) {
                return Some((i, j));
            }
        }
    }
    None
}

pub(crate) fn parse_contours(
    text: &str,
) -> std::result::Result<Vec<CellContour>, (Option<usize>, String)> {
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let headers = rdr.headers().map_err(|e| (None, e.to_string()))?.clone();
    let col = |name: &str| {
        headers.iter().position(|h| h == name).ok_or((
            None,
            format!("missing column `{name}` (need cell,x_um,y_um)"),
        ))
    };
    let (ci, xi, yi) = (col("cell")?, col("x_um")?, col("y_um")?);
    let mut cells: Vec<CellContour> = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        let row = k + 1;
        let rec = rec.map_err(|e| (Some(row), e.to_string()))?;
        let field = |i: usize, name: &str| -> std::result::Result<f64, (Option<usize>, String)> {
            let v = rec.get(i).unwrap_or("");
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or((Some(row), format!("{name} = `{v}` is not a finite number")))
        };
        let cell_text = rec.get(ci).unwrap_or("");
        let cell: usize = cell_text.parse().map_err(|_| {
            (
                Some(row),
                format!("cell = `{cell_text}` is not a cell index"),
            )
        })?;
        let p = [field(xi, "x_um")?, field(yi, "y_um")?];
        if p[0].abs() > MAX_COORD_UM || p[1].abs() > MAX_COORD_UM {
            return Err((
                Some(row),
                format!("({}, {}) µm is beyond ±{MAX_COORD_UM} µm: a cell is about 8 µm across (wrong unit?)", p[0], p[1]),
            ));
        }
        match cells.last_mut() {
            Some(c) if c.cell == cell => c.points_um.push(p),
            _ => {
                if cells.iter().any(|c| c.cell == cell) {
                    return Err((Some(row), format!("rows of cell {cell} are not contiguous")));
                }
                cells.push(CellContour {
                    cell,
                    points_um: vec![p],
                });
            }
        }
    }
    if cells.is_empty() {
        return Err((None, "no contour points".into()));
    }
    for c in &mut cells {
        if c.points_um.len() < 3 {
            return Err((
                None,
                format!(
                    "cell {} has {} points; a closed outline needs at least 3",
                    c.cell,
                    c.points_um.len()
                ),
            ));
        }
        if c.points_um.len() > MAX_POINTS_PER_CELL {
            return Err((
                None,
                format!(
                    "cell {} has {} points; at most {MAX_POINTS_PER_CELL} are read",
                    c.cell,
                    c.points_um.len()
                ),
            ));
        }
        if let Some((i, j)) = self_crossing(&c.points_um) {
            return Err((
                None,
                format!(
                    "cell {}'s outline crosses itself (segments from points {i} and {j}): \
                     a membrane cannot, and its area would be meaningless",
                    c.cell
                ),
            ));
        }
        let a = c.signed_area_um2();
        if a == 0.0 || a.is_nan() {
            return Err((None, format!("cell {} encloses no area", c.cell)));
        }
        if a < 0.0 {
            c.points_um.reverse();
        }
    }
    Ok(cells)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perimeter_and_reduced_area_of_a_square_and_a_fine_circle() {
        let square = CellContour {
            cell: 0,
            points_um: vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]],
        };
        assert!((square.perimeter_um() - 8.0).abs() < 1e-12);
        assert!((square.reduced_area() - std::f64::consts::PI / 4.0).abs() < 1e-12);
        let n = 2000;
        let circle = CellContour {
            cell: 0,
            points_um: (0..n)
                .map(|k| {
                    let t = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                    [3.0 * t.cos(), 3.0 * t.sin()]
                })
                .collect(),
        };
        // A regular n-gon: τ = (π/n) / tan(π/n) ≈ 1 − (π/n)²/3.
        assert!((circle.reduced_area() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn round_trip_and_orientation() {
        let square_cw = CellContour {
            cell: 0,
            points_um: vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]],
        };
        let text = contours_to_csv(&[square_cw]);
        let back = parse_contours(&text).unwrap();
        assert_eq!(back.len(), 1);
        assert!(
            (back[0].signed_area_um2() - 1.0).abs() < 1e-12,
            "reoriented to counter-clockwise"
        );
    }

    #[test]
    fn a_figure_eight_and_absurd_coordinates_are_refused() {
        // Two lobes through the origin: (0,0) → (2,2) → (2,-2)... a bow tie.
        let eight = "cell,x_um,y_um\n0,0,0\n0,2,2\n0,2,-2\n0,0,0.0001\n0,-2,2\n0,-2,-2\n";
        let e = parse_contours(eight).unwrap_err().1;
        assert!(e.contains("crosses itself"), "{e}");
        let square = "cell,x_um,y_um\n0,0,0\n0,1,0\n0,1,1\n0,0,1\n";
        assert!(parse_contours(square).is_ok());
        let huge = "cell,x_um,y_um\n0,0,0\n0,1e12,0\n0,1e12,1e12\n";
        assert!(parse_contours(huge).unwrap_err().1.contains("wrong unit"));
    }

    #[test]
    fn bad_rows_are_named() {
        let err = parse_contours("cell,x_um,y_um\n0,0,0\n0,1,x\n").unwrap_err();
        assert_eq!(err.0, Some(2));
        assert!(parse_contours("a,b\n1,2\n").is_err());
        assert!(parse_contours("cell,x_um,y_um\n0,0,0\n1,1,1\n0,2,2\n").is_err());
        assert!(parse_contours("cell,x_um,y_um\n0,0,0\n0,1,1\n").is_err());
    }
}
