//! Weighting functions for bracket merging, exactly as colour-hdri 0.2.6
//! (`colour_hdri.generation.weighting_functions`) defines them, chosen by name.

/// A named weighting function `w(z)` of a normalised pixel value `z ∈ [0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Weighting {
    /// Debevec & Malik 1997 triangle: `z − 0.01` for `z ≤ 0.5`, `0.99 − z` above,
    /// divided by its maximum over the array it is applied to, negatives set to 0.
    #[default]
    Debevec1997,
    /// Hat `1 − (2z − 1)^12`.
    Hat,
    /// Normal distribution `exp(−(z − μ)² / 2σ²)`, μ = 0.5, σ = 0.15.
    Normal,
    /// Double sigmoid anchored at 0.025 / 0.2 / 0.8 / 0.975, k = 2 (Mansencal 2024).
    DoubleSigmoid,
}

/// Every weighting, in the order names are listed in messages.
pub const ALL_WEIGHTINGS: [Weighting; 4] = [
    Weighting::Debevec1997,
    Weighting::Hat,
    Weighting::Normal,
    Weighting::DoubleSigmoid,
];

impl Weighting {
    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Weighting::Debevec1997 => "debevec1997",
            Weighting::Hat => "hat",
            Weighting::Normal => "normal",
            Weighting::DoubleSigmoid => "double-sigmoid",
        }
    }

    /// Looks a weighting up by name (case-insensitive; `_` and `-` are interchangeable).
    pub fn from_name(name: &str) -> Option<Self> {
        let n = name.to_ascii_lowercase().replace('_', "-");
        ALL_WEIGHTINGS.into_iter().find(|w| w.name() == n || (n == "debevec" && *w == Weighting::Debevec1997))
    }

    /// Comma-separated list of the known names.
    pub fn known_names() -> String {
        ALL_WEIGHTINGS.map(|w| w.name()).join(", ")
    }

    /// The weight before normalisation. Only [`Weighting::Debevec1997`] is normalised
    /// afterwards (see [`Weighting::normaliser`] and [`Weighting::weight`]).
    pub fn raw_weight(self, z: f64) -> f64 {
        match self {
            Weighting::Debevec1997 => debevec1997_unnormalised(z),
            Weighting::Hat => hat_function(z),
            Weighting::Normal => normal_distribution_function(z, 0.5, 0.15),
            Weighting::DoubleSigmoid => double_sigmoid_anchored_function(z, 0.025, 0.2, 0.8, 0.975, 2.0),
        }
    }

    /// The divisor colour-hdri applies to the raw weights of one array: the maximum raw
    /// weight over `values` for Debevec 1997 (`w /= np.max(w)`), 1 for the others.
    pub fn normaliser<I: IntoIterator<Item = f64>>(self, values: I) -> f64 {
        match self {
            Weighting::Debevec1997 => values
                .into_iter()
                .map(debevec1997_unnormalised)
                .fold(f64::NEG_INFINITY, f64::max),
            _ => 1.0,
        }
    }

    /// The weight of `z` given the array's normaliser (from [`Weighting::normaliser`]).
    pub fn weight(self, z: f64, normaliser: f64) -> f64 {
        match self {
            Weighting::Debevec1997 => {
                let w = debevec1997_unnormalised(z) / normaliser;
                if w < 0.0 {
                    0.0
                } else {
                    w
                }
            }
            _ => self.raw_weight(z),
        }
    }

    /// The weights of the `n` samples `linspace(0, 1, n)` (what `g_solve` uses).
    pub fn weights_of_linspace(self, n: usize) -> Vec<f64> {
        let z = linspace01(n);
        let norm = self.normaliser(z.iter().copied());
        z.iter().map(|&v| self.weight(v, norm)).collect()
    }
}

/// `numpy.linspace(0, 1, n)` to the last bit: `i · step` with `step = 1 / (n − 1)`, last = 1.
pub fn linspace01(n: usize) -> Vec<f64> {
    match n {
        0 => vec![],
        1 => vec![0.0],
        _ => {
            let step = 1.0 / (n - 1) as f64;
            let mut v: Vec<f64> = (0..n).map(|i| i as f64 * step).collect();
            v[n - 1] = 1.0;
            v
        }
    }
}

/// Debevec 1997 triangle before normalisation (domain 0.01 – 0.99):
/// `z − 0.01` for `z ≤ 0.5`, `0.99 − z` otherwise (Debevec & Malik 1997, eq. 4).
pub fn debevec1997_unnormalised(z: f64) -> f64 {
    const L: f64 = 0.01;
    const H: f64 = 0.99;
    if z <= (L + H) / 2.0 {
        z - L
    } else {
        H - z
    }
}

/// Hat function `1 − (2z − 1)^12` (colour-hdri `hat_function`).
pub fn hat_function(z: f64) -> f64 {
    1.0 - (2.0 * z - 1.0).powi(12)
}

/// Normal distribution weighting `exp(−(z − μ)² / (2σ²))` (colour-hdri `normal_distribution_function`).
pub fn normal_distribution_function(z: f64, mu: f64, sigma: f64) -> f64 {
    (-(z - mu).powi(2) / (2.0 * sigma.powi(2))).exp()
}

/// Double sigmoid anchored at `l_in < l_out < h_in < h_out` with exponent `k`
/// (colour-hdri `double_sigmoid_anchored_function`, Mansencal 2024).
pub fn double_sigmoid_anchored_function(z: f64, l_in: f64, l_out: f64, h_in: f64, h_out: f64, k: f64) -> f64 {
    let sigmoid = |x: f64, c: f64, d: f64| 1.0 / (1.0 + (1.0 / ((x - c) / (d - c)) - 1.0).powf(k));
    if z <= l_in {
        0.0
    } else if z <= l_out {
        sigmoid(z, l_in, l_out)
    } else if z < h_in {
        1.0
    } else if z < h_out {
        1.0 - sigmoid(z, h_in, h_out)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Docstring examples of colour-hdri 0.2.6 (printed to 8 decimals, so tolerance 5e-9).
    #[test]
    fn colour_hdri_docstring_examples() {
        let z = linspace01(10);
        let cases: [(Weighting, [f64; 10]); 4] = [
            (Weighting::Normal, [0.00386592, 0.03470859, 0.18002174, 0.53940751, 0.93371212, 0.93371212, 0.53940751, 0.18002174, 0.03470859, 0.00386592]),
            (Weighting::Hat, [0.0, 0.95099207, 0.99913557, 0.99999812, 1.0, 1.0, 0.99999812, 0.99913557, 0.95099207, 0.0]),
            (Weighting::Debevec1997, [0.0, 0.23273657, 0.48849105, 0.74424552, 1.0, 1.0, 0.74424552, 0.48849105, 0.23273657, 0.0]),
            (Weighting::DoubleSigmoid, [0.0, 0.48413098, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.48413098, 0.0]),
        ];
        for (w, expected) in cases {
            let norm = w.normaliser(z.iter().copied());
            for (i, (&zi, e)) in z.iter().zip(expected).enumerate() {
                let got = w.weight(zi, norm);
                assert!((got - e).abs() < 5e-9, "{} at {i}: {got} vs {e}", w.name());
            }
        }
    }

    #[test]
    fn names_round_trip() {
        for w in ALL_WEIGHTINGS {
            assert_eq!(Weighting::from_name(w.name()), Some(w));
        }
        assert_eq!(Weighting::from_name("double_sigmoid"), Some(Weighting::DoubleSigmoid));
        assert_eq!(Weighting::from_name("triangle"), None);
    }
}
