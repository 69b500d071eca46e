//! Gauss–Legendre quadrature (Golub & Welsch 1969 nodes found by Newton iteration on the
//! Legendre polynomial, as in Numerical Recipes 3rd ed. §4.6 `gauleg`).

/// Nodes and weights of the `n`-point Gauss–Legendre rule on [−1, 1].
///
/// Exact for polynomials of degree ≤ 2n − 1; nodes are accurate to ~1e-15.
///
/// ```
/// let (x, w) = luxcheck::synth::quadrature::gauss_legendre(5);
/// let integral: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(8)).sum();
/// assert!((integral - 2.0 / 9.0).abs() < 1e-14);
/// ```
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    let m = n.div_ceil(2);
    for i in 0..m {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p1, mut p2) = (1.0, 0.0);
            for j in 0..n {
                let p3 = p2;
                p2 = p1;
                p1 = ((2 * j + 1) as f64 * z * p2 - j as f64 * p3) / (j + 1) as f64;
            }
            dp = n as f64 * (z * p1 - p2) / (z * z - 1.0);
            let z1 = z;
            z = z1 - p1 / dp;
            if (z - z1).abs() < 1e-15 {
                break;
            }
        }
        x[i] = -z;
        x[n - 1 - i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
        w[n - 1 - i] = w[i];
    }
    (x, w)
}

/// `∫_a^b f(x) dx` by the `n`-point Gauss–Legendre rule.
pub fn integrate(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let (x, w) = gauss_legendre(n);
    let half = 0.5 * (b - a);
    let mid = 0.5 * (a + b);
    x.iter().zip(&w).map(|(xi, wi)| wi * f(mid + half * xi)).sum::<f64>() * half
}

/// Breakpoints grading an interval [a, b] geometrically towards `a`: a, a + d σ^m, …, a + d σ, b
/// with d = b − a. Splitting a quadrature at these points restores fast convergence for
/// integrands with a cusp (|x − a|-like behaviour) at `a`.
pub fn graded_breakpoints(a: f64, b: f64, levels: usize, ratio: f64) -> Vec<f64> {
    let d = b - a;
    let mut pts = vec![a];
    for k in (1..=levels).rev() {
        pts.push(a + d * ratio.powi(k as i32));
    }
    pts.push(b);
    pts
}
