//! The parameters of a run that change its results, typed, and the one comparison of two
//! parameter sets that `--resume`, `compare` and `merge-results` share.
//!
//! A run records its parameters as a JSON object (journal header and `summary.json`
//! `parameters`): the keys of [`RunParameters::to_map`] plus, for a sharded run, `shard`, and,
//! in `summary.json`, `input_set` (the fingerprint of the whole input set). Readers compare
//! those objects with [`diff`]; each caller names the keys it leaves out and why.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::compare::{CompareOptions, Tier};
use crate::photometry::IlluminanceMethod;

/// Default Monte Carlo sample count of the uncertainty budget.
pub const DEFAULT_MC_SAMPLES: usize = 1000;

/// A run's parameters as recorded in its journal and summary: name → JSON value.
pub type ParameterMap = BTreeMap<String, serde_json::Value>;

/// Key of the shard `I/N` of a sharded run.
pub const SHARD_KEY: &str = "shard";
/// Key of the input-set fingerprint (in `summary.json`).
pub const INPUT_SET_KEY: &str = "input_set";
/// Key of the per-frame plots switch (changes no result).
pub const PLOTS_KEY: &str = "plots";

/// What a run computes with. Everything here can change a result row, except `plots`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunParameters {
    /// Calibration methods; one result row per frame and method.
    pub methods: Vec<IlluminanceMethod>,
    /// Worst tier that still passes.
    pub require_tier: Tier,
    /// Comparison settings (bootstrap resamples and tile, seed, noise floor).
    pub compare: CompareOptions,
    /// Fit the explanatory models and run the uncertainty budget ([`crate::explain`]).
    pub explain: bool,
    /// Monte Carlo samples of the uncertainty budget (seeded by `compare.seed`).
    pub mc_samples: usize,
    /// Write per-frame plots.
    pub plots: bool,
    /// The lensfun database folder given explicitly (`--lensfun-db`); recorded when given.
    pub lensfun_db: Option<std::path::PathBuf>,
}

impl Default for RunParameters {
    fn default() -> Self {
        Self {
            methods: vec![IlluminanceMethod::Exact, IlluminanceMethod::Lagarde2016],
            require_tier: Tier::B,
            compare: CompareOptions::default(),
            explain: true,
            mc_samples: DEFAULT_MC_SAMPLES,
            plots: true,
            lensfun_db: None,
        }
    }
}

impl RunParameters {
    /// The parameters as the journal header and `summary.json` record them. The exposure
    /// convention and the demosaic are fixed in this version and recorded so that a later
    /// version that makes them choosable can tell old runs apart.
    pub fn to_map(&self, shard: Option<(usize, usize)>) -> ParameterMap {
        let mut p = ParameterMap::new();
        p.insert("methods".into(), serde_json::json!(self.methods.iter().map(|m| m.name()).collect::<Vec<_>>()));
        p.insert("require_tier".into(), serde_json::json!(self.require_tier.name()));
        p.insert("bootstrap".into(), serde_json::json!(self.compare.bootstrap_samples));
        p.insert("bootstrap_tile_px".into(), serde_json::json!(self.compare.tile));
        p.insert("seed".into(), serde_json::json!(self.compare.seed));
        p.insert("noise_floor".into(), serde_json::json!(self.compare.noise_floor));
        p.insert("convention".into(), serde_json::json!("saturation_based_speed"));
        p.insert("demosaic".into(), serde_json::json!("superpixel"));
        p.insert("explain".into(), serde_json::json!(self.explain));
        p.insert("mc_samples".into(), serde_json::json!(self.mc_samples));
        p.insert(PLOTS_KEY.into(), serde_json::json!(self.plots));
        if let Some(dir) = &self.lensfun_db {
            p.insert("lensfun_db".into(), serde_json::json!(dir.display().to_string()));
        }
        if let Some((i, n)) = shard {
            p.insert(SHARD_KEY.into(), serde_json::json!(format!("{i}/{n}")));
        }
        p
    }
}

/// One parameter whose value differs between two runs (`None`: absent in that run).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Difference {
    /// The parameter's key.
    pub key: String,
    /// Its value in the first run (the journal's, the baseline's, the first shard's).
    pub first: Option<serde_json::Value>,
    /// Its value in the second run.
    pub second: Option<serde_json::Value>,
}

impl std::fmt::Display for Difference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let show = |v: &Option<serde_json::Value>| v.as_ref().map_or_else(|| "(absent)".to_string(), |v| v.to_string());
        write!(f, "{}: {} → {}", self.key, show(&self.first), show(&self.second))
    }
}

/// The parameters whose values differ between `first` and `second`, sorted by key, leaving
/// out the keys in `ignore`.
pub fn diff(first: &ParameterMap, second: &ParameterMap, ignore: &[&str]) -> Vec<Difference> {
    let mut keys: Vec<&String> = first.keys().chain(second.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .filter(|k| !ignore.contains(&k.as_str()))
        .filter(|k| first.get(*k) != second.get(*k))
        .map(|k| Difference { key: k.clone(), first: first.get(k).cloned(), second: second.get(k).cloned() })
        .collect()
}

/// The differences as `key: a → b; …` (empty when there are none).
pub fn describe(differences: &[Difference]) -> String {
    differences.iter().map(|d| d.to_string()).collect::<Vec<_>>().join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_parameters_record_the_keys_a_run_has_always_written() {
        let p = RunParameters::default().to_map(None);
        let keys: Vec<&str> = p.keys().map(String::as_str).collect();
        assert_eq!(keys, ["bootstrap", "bootstrap_tile_px", "convention", "demosaic", "explain", "mc_samples", "methods", "noise_floor", "plots", "require_tier", "seed"]);
        assert_eq!(p["methods"], serde_json::json!(["exact", "lagarde2016"]));
        assert_eq!(p["seed"], serde_json::json!(0x1c5_c4ec));
        assert_eq!(RunParameters::default().to_map(Some((1, 4)))[SHARD_KEY], serde_json::json!("1/4"));
    }

    #[test]
    fn diff_names_each_differing_key_with_both_values_and_skips_ignored_ones() {
        let a = RunParameters::default().to_map(Some((0, 2)));
        let mut changed = RunParameters::default();
        changed.compare.bootstrap_samples = 200;
        changed.plots = false;
        let b = changed.to_map(None);
        let d = diff(&a, &b, &[PLOTS_KEY]);
        assert_eq!(describe(&d), "bootstrap: 1000 → 200; shard: \"0/2\" → (absent)");
        assert!(diff(&a, &a, &[]).is_empty());
    }
}
