//! Small shared maths with no luxcheck dependency (a leaf module: nothing here imports
//! another luxcheck module), each function tested against published values:
//!
//! - [`matrix3`]: 3×3 matrix product, matrix–vector product, inverse (row-major `[[f64; 3]; 3]`).
//! - [`quantile`]: sample quantiles, Hyndman & Fan (1996) definitions 7 and 8, and the
//!   weighted median.
//! - [`fnv`]: the FNV-1a 64-bit hash (a stable change detector and seed mixer).
//! - [`fraction`]: the one parser of numbers written as `0.004`, `1/250` or `1/3.2`
//!   (exposure times in manifests, EXIF rationals, command-line flags).

pub mod fnv;
pub mod fraction;
pub mod matrix3;
pub mod quantile;

pub use fnv::Fnv64;
pub use fraction::{parse_fraction, Fraction, FractionError};
pub use matrix3::{diagonal, invert, matmul, matvec, Matrix3, IDENTITY};
pub use quantile::{type7_quantile, type8_quantiles, weighted_median};
