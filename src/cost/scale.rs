//! How the grid discretises the continuous energies, so that the same weights give the same
//! surface at any grid size.
//!
//! With a developed sheet size `W x H` (data units) and an `R x C` grid, the rest spacings are
//! `hc = W/(C-1)` between columns and `hr = H/(R-1)` between rows, and a cell has area
//! `a = hc*hr`. The weights are made pure numbers by one reference length, `h0`, the spacing of
//! the paper's 15x20 grid on the same sheet: `h0^2 = W*H / (14*19)`. It depends on the sheet,
//! not on the grid, so it is a length in the data's units. Each term is then a quadrature of one
//! continuous energy (every cost stays in data units squared):
//!
//! | term | continuous energy | per residual |
//! |---|---|---|
//! | global attraction | `(1/h0^2) * integral of dist^2 dA` | inner vertex: `a/h0^2` |
//! | boundary attraction | `(lb/h0) * integral of dist^2 along the border` | border vertex: `lb * l/h0`, `l` its share of the border (`hc` or `hr`, a corner half of each) |
//! | bending | `ls * h0^2 * integral of (M_ss^2 + 2 M_st^2 + M_tt^2) dA` | second difference across rows `ls*h0^2*a/hr^4`, across columns `ls*h0^2*a/hc^4`, mixed `2*ls*h0^2*a/(hr*hc)^2` |
//! | temporal | `(lt/h0^2) * integral of abs(M - M_prev)^2 dA` | vertex: `lt*a/h0^2` |
//! | inextensibility | `lx * integral of the squared strains of the 8-neighbour edges dA` | edge: `2*lx*w/L^2` on the length residual, `w = a` for row and column edges, `2a` for diagonals |
//!
//! On the paper's 15x20 grid every factor is 1 up to the cells' aspect ratio (`hc/hr`, within 2%
//! of 1 on the default sheet), so the weights keep the meaning they had when the terms were
//! sums over vertices in grid-index units. On a finer grid each residual counts for less and
//! there are more of them: the sums converge to the integrals.

/// Grids of this many rows and columns define the reference spacing `h0` (the paper's size).
pub const REFERENCE_GRID: (usize, usize) = (15, 20);

/// The discretisation of one grid over one sheet (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Discretisation {
    /// Grid rows R.
    pub rows: usize,
    /// Grid columns C.
    pub cols: usize,
    /// Rest spacing between rows, `H/(R-1)`, data units.
    pub row_step: f64,
    /// Rest spacing between columns, `W/(C-1)`, data units.
    pub col_step: f64,
    /// The reference length `h0`: the spacing of a 15x20 grid on the same sheet, data units.
    pub reference: f64,
}

impl Discretisation {
    /// For an `rows x cols` grid on a sheet of developed size `[width, height]` (along the
    /// columns and along the rows, data units, both > 0).
    pub fn new(rows: usize, cols: usize, size: [f64; 2]) -> Discretisation {
        let (r0, c0) = REFERENCE_GRID;
        Discretisation {
            rows,
            cols,
            row_step: size[1] / (rows - 1) as f64,
            col_step: size[0] / (cols - 1) as f64,
            reference: (size[0] * size[1] / ((r0 - 1) * (c0 - 1)) as f64).sqrt(),
        }
    }

    /// Cell area `a = hr * hc`.
    pub fn cell_area(&self) -> f64 {
        self.row_step * self.col_step
    }

    /// Weight of one inner vertex's data residual (and, times lambda_t, of one temporal residual):
    /// `a / h0^2`.
    pub fn area_weight(&self) -> f64 {
        self.cell_area() / (self.reference * self.reference)
    }

    /// Per vertex (length R*C): its share of the border's length over `h0`; 0 for inner
    /// vertices.
    pub fn border_weights(&self) -> Vec<f64> {
        let (rows, cols) = (self.rows, self.cols);
        let mut out = vec![0.0; rows * cols];
        for r in 0..rows {
            for c in 0..cols {
                let on_row_side = r == 0 || r + 1 == rows;
                let on_col_side = c == 0 || c + 1 == cols;
                let length = match (on_row_side, on_col_side) {
                    (true, true) => 0.5 * (self.row_step + self.col_step),
                    (true, false) => self.col_step,
                    (false, true) => self.row_step,
                    (false, false) => continue,
                };
                out[r * cols + c] = length / self.reference;
            }
        }
        out
    }

    /// Factors of the bending residuals: second difference across rows, across columns, and the
    /// mixed one (the factor 2 of `2 M_st^2` not included): `h0^2 a / h^4` each.
    pub fn bending_weights(&self) -> [f64; 3] {
        let h2 = self.reference * self.reference;
        let a = self.cell_area();
        [
            h2 * a / self.row_step.powi(4),
            h2 * a / self.col_step.powi(4),
            h2 * a / (a * a),
        ]
    }

    /// Factor of each inextensibility residual (a length, about `|m-k| - L`), per edge `(a, b)`
    /// of `edges` with rest length `rest`: `w / L^2` with `w = a` for row and column edges and
    /// `2a` for diagonals, so that the term is the area integral of squared edge strains.
    pub fn edge_weights(&self, edges: &[(usize, usize)], rest: &[f64]) -> Vec<f64> {
        let a = self.cell_area();
        edges
            .iter()
            .zip(rest)
            .map(|(&(p, q), &l)| {
                let (rp, cp) = (p / self.cols, p % self.cols);
                let (rq, cq) = (q / self.cols, q % self.cols);
                let diagonal = rp != rq && cp != cq;
                let w = if diagonal { 2.0 * a } else { a };
                w / (l * l)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;

    #[test]
    fn paper_grid_on_a_square_celled_sheet_has_unit_factors() {
        // 14 x 19 cells of 1 cm: the reference grid itself, square cells.
        let d = Discretisation::new(15, 20, [0.19, 0.14]);
        assert!((d.reference - 0.01).abs() < 1e-15);
        assert!((d.area_weight() - 1.0).abs() < 1e-12);
        for w in d.bending_weights() {
            assert!((w - 1.0).abs() < 1e-9, "{w}");
        }
        let b = d.border_weights();
        let g = Grid::zeros(15, 20);
        for v in g.border_vertices() {
            assert!((b[v] - 1.0).abs() < 1e-12);
        }
        assert!(g.inner_vertices().iter().all(|&v| b[v] == 0.0));
        let edges = g.edges();
        let (hc, hr): (f64, f64) = (0.19 / 19.0, 0.14 / 14.0);
        let rest: Vec<f64> = edges
            .iter()
            .map(|&(a, b)| {
                let (dr, dc) = (b / 20 != a / 20, b % 20 != a % 20);
                match (dr, dc) {
                    (false, _) => hc,
                    (true, false) => hr,
                    (true, true) => hc.hypot(hr),
                }
            })
            .collect();
        for w in d.edge_weights(&edges, &rest) {
            assert!((w - 1.0).abs() < 1e-9, "{w}");
        }
    }

    #[test]
    fn sums_converge_to_the_integrals() {
        // Total data weight = sheet area / h0^2 up to the missing border strip; total border
        // weight = perimeter / h0 exactly; both the same at any resolution.
        let size = [0.32, 0.24];
        let coarse = Discretisation::new(15, 20, size);
        for (rows, cols) in [(64, 64), (128, 128), (30, 40)] {
            let d = Discretisation::new(rows, cols, size);
            assert_eq!(d.reference, coarse.reference);
            let perimeter: f64 = d.border_weights().iter().sum::<f64>() * d.reference;
            assert!((perimeter - 2.0 * (size[0] + size[1])).abs() < 1e-12);
            let inner = ((rows - 2) * (cols - 2)) as f64 * d.area_weight();
            let area = size[0] * size[1] / (d.reference * d.reference);
            assert!(inner < area && inner > area * (1.0 - 4.0 / rows.min(cols) as f64));
            // Bending of a cylinder of curvature k along the columns: M_ss = k, energy h0^2 k^2 A.
            let k = 5.0;
            let second = k * d.col_step * d.col_step;
            let e = (rows * (cols - 2)) as f64 * d.bending_weights()[1] * second * second;
            let exact = d.reference.powi(2) * k * k * size[0] * size[1];
            assert!((e / exact - 1.0).abs() < 3.0 / cols as f64, "{e} {exact}");
        }
    }
}
