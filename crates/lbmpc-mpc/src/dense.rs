//! Tiny row-major dense kernels for the solver's hot loop.
//!
//! The matrices here are a few rows wide (n, κm ≤ ~10), where a generic
//! library's dispatch costs more than the arithmetic; these loops allocate
//! nothing. [`Dims`] lets the solver be monomorphized for the common small
//! sizes: with compile-time n and κm the loops below unroll completely and
//! most bounds checks vanish (about 3× faster for the paper problem).

/// Problem dimensions n (states) and p = κm (lifted inputs), either known at
/// compile time ([`Fixed`]) or at run time ([`Dynamic`]).
pub(crate) trait Dims: Copy {
    fn n(self) -> usize;
    fn p(self) -> usize;
}

/// Compile-time dimensions.
#[derive(Clone, Copy)]
pub(crate) struct Fixed<const N: usize, const P: usize>;

impl<const N: usize, const P: usize> Dims for Fixed<N, P> {
    #[inline(always)]
    fn n(self) -> usize {
        N
    }
    #[inline(always)]
    fn p(self) -> usize {
        P
    }
}

/// Run-time dimensions (any size).
#[derive(Clone, Copy)]
pub(crate) struct Dynamic {
    pub(crate) n: usize,
    pub(crate) p: usize,
}

impl Dims for Dynamic {
    #[inline(always)]
    fn n(self) -> usize {
        self.n
    }
    #[inline(always)]
    fn p(self) -> usize {
        self.p
    }
}

/// y = A x, A is `rows × cols` row-major.
#[inline(always)]
pub(crate) fn matvec(a: &[f64], rows: usize, cols: usize, x: &[f64], y: &mut [f64]) {
    for i in 0..rows {
        let row = &a[i * cols..(i + 1) * cols];
        y[i] = row.iter().zip(x).map(|(r, v)| r * v).sum();
    }
}

/// y += A x.
#[inline(always)]
pub(crate) fn matvec_add(a: &[f64], rows: usize, cols: usize, x: &[f64], y: &mut [f64]) {
    for i in 0..rows {
        let row = &a[i * cols..(i + 1) * cols];
        y[i] += row.iter().zip(x).map(|(r, v)| r * v).sum::<f64>();
    }
}

/// y += Aᵀ x, A is `rows × cols` (so x has `rows` entries, y has `cols`).
#[inline(always)]
pub(crate) fn matvec_t_add(a: &[f64], rows: usize, cols: usize, x: &[f64], y: &mut [f64]) {
    for i in 0..rows {
        let xi = x[i];
        let row = &a[i * cols..(i + 1) * cols];
        for (yj, r) in y.iter_mut().zip(row) {
            *yj += r * xi;
        }
    }
}

/// C = Aᵀ B with A `k × m`, B `k × n`, C `m × n`.
#[inline(always)]
pub(crate) fn mat_t_mat(a: &[f64], b: &[f64], k: usize, m: usize, n: usize, c: &mut [f64]) {
    c[..m * n].fill(0.0);
    for l in 0..k {
        let arow = &a[l * m..(l + 1) * m];
        let brow = &b[l * n..(l + 1) * n];
        for i in 0..m {
            let ai = arow[i];
            let crow = &mut c[i * n..(i + 1) * n];
            for (cij, bj) in crow.iter_mut().zip(brow) {
                *cij += ai * bj;
            }
        }
    }
}

/// C = A B with A `m × k`, B `k × n`.
#[inline(always)]
pub(crate) fn mat_mat(a: &[f64], b: &[f64], m: usize, k: usize, n: usize, c: &mut [f64]) {
    c[..m * n].fill(0.0);
    for i in 0..m {
        let crow = &mut c[i * n..(i + 1) * n];
        for l in 0..k {
            let ail = a[i * k + l];
            let brow = &b[l * n..(l + 1) * n];
            for (cij, bj) in crow.iter_mut().zip(brow) {
                *cij += ail * bj;
            }
        }
    }
}

/// In-place Cholesky A = L Lᵀ of an `n × n` SPD matrix (lower triangle
/// overwritten with L). Returns false on a non-positive or non-finite pivot.
#[inline(always)]
pub(crate) fn cholesky(a: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        let inv = 1.0 / d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s * inv;
        }
    }
    true
}

/// Solves L Lᵀ x = b in place for `cols` right-hand sides stored as the
/// columns of the row-major `n × cols` matrix `b`. Row by row, so there are
/// 2n divisions whatever `cols` is (they dominate the latency for tiny n).
#[inline(always)]
pub(crate) fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64], cols: usize) {
    for i in 0..n {
        let inv = 1.0 / l[i * n + i];
        for c in 0..cols {
            let mut s = b[i * cols + c];
            for k in 0..i {
                s -= l[i * n + k] * b[k * cols + c];
            }
            b[i * cols + c] = s * inv;
        }
    }
    for i in (0..n).rev() {
        let inv = 1.0 / l[i * n + i];
        for c in 0..cols {
            let mut s = b[i * cols + c];
            for k in i + 1..n {
                s -= l[k * n + i] * b[k * cols + c];
            }
            b[i * cols + c] = s * inv;
        }
    }
}

/// Solves M X = B for an `f × f` symmetric positive definite M (row-major,
/// overwritten) and the `cols` columns of the row-major `f × cols` matrix B
/// (overwritten with X). Returns false if M is not (numerically) positive
/// definite. Sizes 1 and 2 use the explicit inverse — one division and no
/// square root, much shorter latency than a Cholesky factorization for the
/// tiny systems of the Riccati step; larger sizes use [`cholesky`].
#[inline(always)]
pub(crate) fn spd_solve(m: &mut [f64], f: usize, b: &mut [f64], cols: usize) -> bool {
    match f {
        0 => true,
        1 => {
            let a = m[0];
            if a <= 0.0 || !a.is_finite() {
                return false;
            }
            let inv = 1.0 / a;
            b[..cols].iter_mut().for_each(|v| *v *= inv);
            true
        }
        2 => {
            let (a, c, d) = (m[0], 0.5 * (m[1] + m[2]), m[3]);
            let det = a * d - c * c;
            // a > 0 and det > 0 is positive definiteness of a 2×2 matrix.
            if a <= 0.0 || det <= 0.0 || !det.is_finite() {
                return false;
            }
            let inv = 1.0 / det;
            let (b0, b1) = b[..2 * cols].split_at_mut(cols);
            for (x0, x1) in b0.iter_mut().zip(b1.iter_mut()) {
                let (r0, r1) = (*x0, *x1);
                *x0 = (d * r0 - c * r1) * inv;
                *x1 = (a * r1 - c * r0) * inv;
            }
            true
        }
        _ => {
            if !cholesky(m, f) {
                return false;
            }
            cholesky_solve(m, f, b, cols);
            true
        }
    }
}

/// Euclidean norm (the states the solver sees are finite; squares of
/// |x| ≤ 1e150 do not overflow, and larger states overflow σ long before).
#[inline(always)]
pub(crate) fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // tests compare exactly representable results exactly
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_small_spd_system() {
        let a = [4.0, 2.0, 0.4, 2.0, 5.0, 1.0, 0.4, 1.0, 3.0];
        let mut l = a;
        assert!(cholesky(&mut l, 3));
        let mut b = [1.0, 2.0, 3.0];
        cholesky_solve(&l, 3, &mut b, 1);
        let mut r = [0.0; 3];
        matvec(&a, 3, 3, &b, &mut r);
        for (ri, bi) in r.iter().zip([1.0, 2.0, 3.0]) {
            assert!((ri - bi).abs() < 1e-14);
        }
        let mut not_pd = [1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky(&mut not_pd, 2));
    }

    #[test]
    fn spd_solve_agrees_with_cholesky_for_every_size_and_rejects_indefinite() {
        // M = G Gᵀ + I for a fixed G, sizes 1..=4, two right-hand sides.
        for f in 1..=4 {
            let g: Vec<f64> = (0..f * f).map(|k| ((k * 7 % 11) as f64 - 5.0) / 4.0).collect();
            let mut m = vec![0.0; f * f];
            mat_mat(&g, &g.iter().enumerate().map(|(k, _)| g[(k % f) * f + k / f]).collect::<Vec<_>>(), f, f, f, &mut m);
            (0..f).for_each(|i| m[i * f + i] += 1.0);
            let rhs: Vec<f64> = (0..2 * f).map(|k| k as f64 - 1.5).collect();
            let (mut m1, mut x1) = (m.clone(), rhs.clone());
            assert!(spd_solve(&mut m1, f, &mut x1, 2));
            // Residual M X − B, column by column.
            for c in 0..2 {
                for i in 0..f {
                    let r: f64 = (0..f).map(|k| m[i * f + k] * x1[k * 2 + c]).sum::<f64>() - rhs[i * 2 + c];
                    assert!(r.abs() < 1e-12, "f = {f}: residual {r}");
                }
            }
        }
        for f in 1..=3 {
            let mut m = vec![0.0; f * f];
            (0..f).for_each(|i| m[i * f + i] = if i == f - 1 { -1.0 } else { 2.0 });
            let mut b = vec![1.0; f];
            assert!(!spd_solve(&mut m, f, &mut b, 1), "f = {f}: indefinite accepted");
        }
        let mut singular = [1.0, 1.0, 1.0, 1.0];
        assert!(!spd_solve(&mut singular, 2, &mut [1.0, 1.0], 1));
    }

    #[test]
    fn products_agree_with_their_definitions() {
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // 2×3
        let b = [1.0, 0.0, 2.0, 1.0]; // 2×2
        let mut c = [0.0; 6];
        mat_t_mat(&a, &b, 2, 3, 2, &mut c); // Aᵀ B: 3×2
        assert_eq!(c, [9.0, 4.0, 12.0, 5.0, 15.0, 6.0]);
        let mut d = [0.0; 6];
        mat_mat(&b, &a, 2, 2, 3, &mut d); // B A: 2×3
        assert_eq!(d, [1.0, 2.0, 3.0, 6.0, 9.0, 12.0]);
        let mut y = [1.0, 1.0, 1.0];
        matvec_t_add(&a, 2, 3, &[1.0, -1.0], &mut y);
        assert_eq!(y, [-2.0, -2.0, -2.0]);
    }
}
