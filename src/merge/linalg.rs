//! Small dense linear algebra for the response recovery: Cholesky factorisation and
//! Householder QR least squares (Golub & Van Loan, *Matrix Computations*, 4th ed.,
//! §4.2 and §5.2). Row-major `Vec<f64>` matrices; sizes here are at most a few hundred.

/// Cholesky factor `L` (row-major, lower triangular) of a symmetric positive-definite
/// `n × n` matrix `a`, or `None` when a pivot is not positive.
pub fn cholesky(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= l[j * n + k] * l[j * n + k];
        }
        if !(d > 0.0) {
            return None;
        }
        let d = d.sqrt();
        l[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            l[i * n + j] = s / d;
        }
    }
    Some(l)
}

/// Solves `L Lᵀ x = b` given the Cholesky factor from [`cholesky`].
pub fn cholesky_solve(l: &[f64], n: usize, b: &[f64]) -> Vec<f64> {
    let mut y = b.to_vec();
    for i in 0..n {
        let mut s = y[i];
        for k in 0..i {
            s -= l[i * n + k] * y[k];
        }
        y[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = y[i];
        for k in i + 1..n {
            s -= l[k * n + i] * y[k];
        }
        y[i] = s / l[i * n + i];
    }
    y
}

/// Least-squares solution of `A x ≈ b` for a full-column-rank `m × n` matrix (`m ≥ n`)
/// by Householder QR (backward stable, no squaring of the condition number).
pub fn lstsq_qr(a: &[f64], m: usize, n: usize, b: &[f64]) -> Vec<f64> {
    assert!(m >= n && a.len() == m * n && b.len() == m);
    let mut r = a.to_vec();
    let mut y = b.to_vec();
    for k in 0..n {
        let norm: f64 = (k..m).map(|i| r[i * n + k].powi(2)).sum::<f64>().sqrt();
        if norm == 0.0 {
            continue;
        }
        let alpha = if r[k * n + k] > 0.0 { -norm } else { norm };
        let mut v: Vec<f64> = (k..m).map(|i| r[i * n + k]).collect();
        v[0] -= alpha;
        let vnorm2: f64 = v.iter().map(|x| x * x).sum();
        if vnorm2 == 0.0 {
            continue;
        }
        for j in k..n {
            let dot: f64 = (k..m).map(|i| v[i - k] * r[i * n + j]).sum();
            let f = 2.0 * dot / vnorm2;
            for i in k..m {
                r[i * n + j] -= f * v[i - k];
            }
        }
        let dot: f64 = (k..m).map(|i| v[i - k] * y[i]).sum();
        let f = 2.0 * dot / vnorm2;
        for i in k..m {
            y[i] -= f * v[i - k];
        }
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let mut s = y[i];
        for j in i + 1..n {
            s -= r[i * n + j] * x[j];
        }
        x[i] = s / r[i * n + i];
    }
    x
}

/// Least-squares polynomial fit of degree `degree` (coefficients highest power first),
/// as `numpy.polyfit`: Vandermonde columns scaled to unit norm, then QR.
pub fn polyfit(x: &[f64], y: &[f64], degree: usize) -> Vec<f64> {
    let m = x.len();
    let n = degree + 1;
    let mut a = vec![0.0; m * n];
    for (i, &xi) in x.iter().enumerate() {
        for j in 0..n {
            a[i * n + j] = xi.powi((degree - j) as i32);
        }
    }
    let scale: Vec<f64> = (0..n).map(|j| (0..m).map(|i| a[i * n + j].powi(2)).sum::<f64>().sqrt()).collect();
    for i in 0..m {
        for j in 0..n {
            if scale[j] > 0.0 {
                a[i * n + j] /= scale[j];
            }
        }
    }
    let c = lstsq_qr(&a, m, n, y);
    c.iter().zip(&scale).map(|(c, s)| if *s > 0.0 { c / s } else { *c }).collect()
}

/// Evaluates a polynomial (highest power first) by Horner's rule, as `numpy.polyval`.
pub fn polyval(coefficients: &[f64], x: f64) -> f64 {
    coefficients.iter().fold(0.0, |acc, &c| acc * x + c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_spd_system() {
        // A = [[4, 2], [2, 3]], b = [2, 1] -> x = [0.5, 0]; analytic.
        let a = [4.0, 2.0, 2.0, 3.0];
        let l = cholesky(&a, 2).unwrap();
        let x = cholesky_solve(&l, 2, &[2.0, 1.0]);
        assert!((x[0] - 0.5).abs() < 1e-15 && x[1].abs() < 1e-15);
        assert!(cholesky(&[1.0, 2.0, 2.0, 1.0], 2).is_none());
    }

    #[test]
    fn polyfit_recovers_exact_polynomial() {
        // y = 3x^3 - x + 0.5 sampled exactly: the fit must return it (to rounding).
        let x: Vec<f64> = (0..50).map(|i| i as f64 / 49.0).collect();
        let y: Vec<f64> = x.iter().map(|x| 3.0 * x * x * x - x + 0.5).collect();
        let c = polyfit(&x, &y, 3);
        for (got, want) in c.iter().zip([3.0, 0.0, -1.0, 0.5]) {
            assert!((got - want).abs() < 1e-10, "{c:?}");
        }
    }

    #[test]
    fn lstsq_of_overdetermined_line() {
        // Fit y = a + b x to (0,0), (1,1), (2,1): normal equations give a = 1/6, b = 1/2.
        let a = [1.0, 0.0, 1.0, 1.0, 1.0, 2.0];
        let x = lstsq_qr(&a, 3, 2, &[0.0, 1.0, 1.0]);
        assert!((x[0] - 1.0 / 6.0).abs() < 1e-14 && (x[1] - 0.5).abs() < 1e-14, "{x:?}");
    }
}
