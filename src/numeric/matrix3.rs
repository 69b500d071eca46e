//! 3×3 matrices, row-major `[[f64; 3]; 3]` (`m[row][column]`), as colour science writes them
//! (colour-science's `vector_dot` / `matrix_dot`): products summed left to right in f64 and
//! the inverse by cofactors (adjugate over determinant; Strang, *Introduction to Linear
//! Algebra*, 5th ed., §5.3). The matrices here (primaries, camera matrices, chromatic
//! adaptation) are well conditioned, so the closed form is as accurate as a factorisation.

/// A 3×3 matrix, row-major.
pub type Matrix3 = [[f64; 3]; 3];

/// The identity matrix.
pub const IDENTITY: Matrix3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// `a · b`.
///
/// ```
/// use luxcheck::numeric::{matmul, IDENTITY};
/// let a = [[1.0, 2.0, 3.0], [0.0, 1.0, 4.0], [5.0, 6.0, 0.0]];
/// assert_eq!(matmul(&a, &IDENTITY), a);
/// ```
pub fn matmul(a: &Matrix3, b: &Matrix3) -> Matrix3 {
    std::array::from_fn(|r| std::array::from_fn(|c| (0..3).map(|k| a[r][k] * b[k][c]).sum()))
}

/// `m · v`.
pub fn matvec(m: &Matrix3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

/// The diagonal matrix `diag(d)`.
pub fn diagonal(d: [f64; 3]) -> Matrix3 {
    std::array::from_fn(|r| std::array::from_fn(|c| if r == c { d[r] } else { 0.0 }))
}

/// Inverse of a 3×3 matrix by cofactors: `adj(m) / det(m)` (not finite for a singular `m`).
///
/// ```
/// use luxcheck::numeric::invert;
/// // Anton & Rorres, *Elementary Linear Algebra*, 11th ed., §1.5 Example 4 (det = −1).
/// let a = [[1.0, 2.0, 3.0], [2.0, 5.0, 3.0], [1.0, 0.0, 8.0]];
/// assert_eq!(invert(a), [[-40.0, 16.0, 9.0], [13.0, -5.0, -3.0], [5.0, -2.0, -1.0]]);
/// ```
pub fn invert(m: Matrix3) -> Matrix3 {
    let cof = |r0: usize, r1: usize, c0: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let det = m[0][0] * cof(1, 2, 1, 2) - m[0][1] * cof(1, 2, 0, 2) + m[0][2] * cof(1, 2, 0, 1);
    let adj = [
        [cof(1, 2, 1, 2), -cof(0, 2, 1, 2), cof(0, 1, 1, 2)],
        [-cof(1, 2, 0, 2), cof(0, 2, 0, 2), -cof(0, 1, 0, 2)],
        [cof(1, 2, 0, 1), -cof(0, 2, 0, 1), cof(0, 1, 0, 1)],
    ];
    adj.map(|row| row.map(|v| v / det))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_of_a_textbook_integer_matrix_is_exact() {
        // Anton & Rorres, Elementary Linear Algebra, §1.5 Example 4: det = −1 and every
        // cofactor is an integer, so the inverse is exact in f64 (no tolerance).
        let a = [[1.0, 2.0, 3.0], [2.0, 5.0, 3.0], [1.0, 0.0, 8.0]];
        let inv = [[-40.0, 16.0, 9.0], [13.0, -5.0, -3.0], [5.0, -2.0, -1.0]];
        assert_eq!(invert(a), inv);
        assert_eq!(matmul(&a, &inv), IDENTITY);
        assert_eq!(matmul(&inv, &a), IDENTITY);
    }

    #[test]
    fn inverse_of_the_srgb_matrix_matches_iec_61966_2_1() {
        // IEC 61966-2-1:1999 §5.2 gives RGB → XYZ and its inverse to 4 decimals; the
        // inverse of the 4-decimal forward matrix agrees with the published inverse to
        // 5e-4 (the rounding of both published matrices).
        let rgb_to_xyz = [[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]];
        let xyz_to_rgb = [[3.2406, -1.5372, -0.4986], [-0.9689, 1.8758, 0.0415], [0.0557, -0.2040, 1.0570]];
        let inv = invert(rgb_to_xyz);
        for r in 0..3 {
            for c in 0..3 {
                assert!((inv[r][c] - xyz_to_rgb[r][c]).abs() < 5e-4, "[{r}][{c}] {} vs {}", inv[r][c], xyz_to_rgb[r][c]);
            }
        }
    }

    #[test]
    fn products_follow_the_row_major_convention() {
        let a = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 10.0]];
        assert_eq!(matvec(&a, [1.0, 0.0, 0.0]), [1.0, 4.0, 7.0]);
        assert_eq!(matvec(&a, [1.0, 1.0, 1.0]), [6.0, 15.0, 25.0]);
        assert_eq!(matmul(&diagonal([2.0, 3.0, 4.0]), &a)[1], [12.0, 15.0, 18.0]);
    }
}
