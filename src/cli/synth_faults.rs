//! `luxcheck synth`'s fault flags: what the synthetic camera does wrong, each recorded in
//! truth.json.

use crate::synth::{NdFilter, SynthSpec};

/// The faults `luxcheck synth` builds into the capture (each recorded in truth.json).
#[derive(Debug, clap::Args)]
pub struct FaultArgs {
    /// Fault: global signal bias (e.g. 0.877193 = 1/1.14).
    #[arg(long, default_value_t = 1.0)]
    pub bias: f64,
    /// Fault: per-pixel cos⁴ off-axis vignetting.
    #[arg(long)]
    pub vignetting: bool,
    /// Fault: flare focal-plane exposure H_f, lx·s.
    #[arg(long, default_value_t = 0.0)]
    pub flare: f64,
    /// Fault: ND filter density, stops (stated in the manifest).
    #[arg(long, default_value_t = 0.0)]
    pub nd_stops: f64,
    /// Fault: ND radial flat-field error c (transmission × (1 + c r²)).
    #[arg(long, default_value_t = 0.0)]
    pub nd_flat_field: f64,
    /// Fault: true lens transmission (the manifest keeps the ISO default 0.9).
    #[arg(long)]
    pub transmission: Option<f64>,
    /// Fault: the sensor clips at this fraction of saturation.
    #[arg(long)]
    pub early_clip: Option<f64>,
    /// Noise-free frames.
    #[arg(long)]
    pub no_noise: bool,
}

impl FaultArgs {
    /// Records the faults in the spec.
    pub fn apply(&self, spec: &mut SynthSpec) {
        spec.faults.bias = self.bias;
        spec.faults.cos4_vignetting = self.vignetting;
        spec.faults.flare_lux_seconds = self.flare;
        if self.nd_stops != 0.0 || self.nd_flat_field != 0.0 {
            spec.faults.nd = Some(NdFilter { stops: self.nd_stops, flat_field_c: self.nd_flat_field });
        }
        spec.faults.transmission = self.transmission;
        spec.faults.early_clip = self.early_clip;
        spec.faults.noise = !self.no_noise;
    }
}
