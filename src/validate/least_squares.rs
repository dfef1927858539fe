//! Bounded linear least squares on normal equations, small and exact: the quadratic
//! `|y - X c|^2 = yy - 2 b.c + c.G c` (with `G = X'X`, `b = X'y`, `yy = y'y`) minimised over
//! the box `lower <= c <= upper` by trying every active set (each unknown free, at its lower or
//! at its upper bound: 3^N sets), which is exact for the four or so unknowns of a calibration.

/// Normal equations of a weighted least-squares problem with `N` unknowns, accumulated row by row.
#[derive(Debug, Clone, Copy)]
pub struct NormalEquations<const N: usize> {
    pub g: [[f64; N]; N],
    pub b: [f64; N],
    pub yy: f64,
}

impl<const N: usize> Default for NormalEquations<N> {
    fn default() -> Self {
        NormalEquations { g: [[0.0; N]; N], b: [0.0; N], yy: 0.0 }
    }
}

impl<const N: usize> NormalEquations<N> {
    /// Adds one observation `y ≈ x.c` with weight `w`.
    pub fn add(&mut self, w: f64, x: &[f64; N], y: f64) {
        for r in 0..N {
            for c in 0..N {
                self.g[r][c] += w * x[r] * x[c];
            }
            self.b[r] += w * x[r] * y;
        }
        self.yy += w * y * y;
    }

    /// The objective at `c`.
    pub fn objective(&self, c: &[f64; N]) -> f64 {
        let mut v = self.yy;
        for r in 0..N {
            v -= 2.0 * self.b[r] * c[r];
            for k in 0..N {
                v += c[r] * self.g[r][k] * c[k];
            }
        }
        v
    }

    /// The minimum over the box and its objective; `None` when no active set gives a
    /// solvable, feasible system.
    pub fn minimise(&self, lower: &[f64; N], upper: &[f64; N]) -> Option<([f64; N], f64)> {
        let mut best: Option<([f64; N], f64)> = None;
        for code in 0..3usize.pow(N as u32) {
            let mut state = [0usize; N];
            let mut rest = code;
            for s in &mut state {
                *s = rest % 3;
                rest /= 3;
            }
            let Some(c) = self.solve_active_set(&state, lower, upper) else { continue };
            let value = self.objective(&c);
            if best.as_ref().is_none_or(|(_, v)| value < *v - 1e-15 * v.abs()) {
                best = Some((c, value));
            }
        }
        best
    }

    /// The solution with the unknowns of state 1 at their lower and of state 2 at their upper
    /// bound and the rest free; `None` when singular or when a free unknown leaves the box.
    fn solve_active_set(&self, state: &[usize; N], lower: &[f64; N], upper: &[f64; N]) -> Option<[f64; N]> {
        let mut c = [0.0f64; N];
        for k in 0..N {
            c[k] = match state[k] {
                1 => lower[k],
                2 => upper[k],
                _ => 0.0,
            };
        }
        let free: Vec<usize> = (0..N).filter(|&k| state[k] == 0).collect();
        if free.is_empty() {
            return Some(c);
        }
        let n = free.len();
        let mut a = vec![vec![0.0f64; n + 1]; n];
        for (i, &r) in free.iter().enumerate() {
            let mut rhs = self.b[r];
            for k in 0..N {
                if state[k] != 0 {
                    rhs -= self.g[r][k] * c[k];
                }
            }
            for (j, &col) in free.iter().enumerate() {
                a[i][j] = self.g[r][col];
            }
            a[i][n] = rhs;
        }
        let solution = solve(a)?;
        for (i, &k) in free.iter().enumerate() {
            let v = solution[i];
            let tol = 1e-12 * (upper[k] - lower[k]);
            if !(v >= lower[k] - tol && v <= upper[k] + tol) {
                return None;
            }
            c[k] = v.clamp(lower[k], upper[k]);
        }
        Some(c)
    }
}

/// Gaussian elimination with partial pivoting on an augmented matrix; `None` when singular.
pub fn solve(mut a: Vec<Vec<f64>>) -> Option<Vec<f64>> {
    let n = a.len();
    let scale = a.iter().flat_map(|row| row[..n].iter()).fold(0.0f64, |m, v| m.max(v.abs()));
    if scale <= 0.0 {
        return None;
    }
    for col in 0..n {
        let pivot = (col..n).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() <= 1e-10 * scale {
            return None;
        }
        a.swap(col, pivot);
        for row in col + 1..n {
            let f = a[row][col] / a[col][col];
            for k in col..=n {
                a[row][k] -= f * a[col][k];
            }
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let mut v = a[row][n];
        for k in row + 1..n {
            v -= a[row][k] * x[k];
        }
        x[row] = v / a[row][row];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y = 2 + 3 x fitted exactly when free; with the slope bounded above by 2.5 the intercept
    /// takes up what it can (the box's corner solution of the one-dimensional problem).
    #[test]
    fn fits_a_line_and_respects_a_bound() {
        let mut eq = NormalEquations::<2>::default();
        for k in 0..10 {
            let x = k as f64;
            eq.add(1.0, &[1.0, x], 2.0 + 3.0 * x);
        }
        let (c, value) = eq.minimise(&[-10.0, -10.0], &[10.0, 10.0]).unwrap();
        assert!((c[0] - 2.0).abs() < 1e-9 && (c[1] - 3.0).abs() < 1e-9 && value.abs() < 1e-6, "{c:?} {value}");
        let (c, _) = eq.minimise(&[-10.0, -10.0], &[10.0, 2.5]).unwrap();
        assert_eq!(c[1], 2.5);
        // With the slope fixed at 2.5 the best intercept is the mean of y - 2.5 x = 2 + 0.5 x.
        assert!((c[0] - (2.0 + 0.5 * 4.5)).abs() < 1e-9, "{c:?}");
    }
}
