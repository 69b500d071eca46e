//! `luxcheck synth`'s scene flags: an analytic sky ([`crate::synth::scenes`]) or a real
//! panorama with its true illuminance.

use std::path::PathBuf;

use anyhow::Context;

use crate::synth::scenes::{CieSky, Scene, SunDisc, SUN_RADIUS_DEG};
use crate::synth::SceneSource;

/// The scene of `luxcheck synth`.
#[derive(Debug, clap::Args)]
pub struct SceneArgs {
    /// Analytic scene: uniform, gradient, sun, cie-overcast, cie-clear.
    #[arg(long, default_value = "sun", value_parser = ["uniform", "gradient", "sun", "cie-overcast", "cie-clear"])]
    pub scene: String,
    /// Use a real equirectangular panorama as the scene instead (calibrated to --lux).
    #[arg(long, conflicts_with = "scene")]
    pub hdri: Option<PathBuf>,
    /// True illuminance of --hdri, lx.
    #[arg(long, requires = "hdri")]
    pub lux: Option<f64>,
    /// Sky luminance of the uniform and sun scenes, cd/m².
    #[arg(long, default_value_t = 4000.0)]
    pub luminance: f64,
    /// Gradient sky L = a + b cos θ: a, cd/m².
    #[arg(long, default_value_t = 3000.0)]
    pub gradient_a: f64,
    /// Gradient sky: b, cd/m².
    #[arg(long, default_value_t = 2000.0)]
    pub gradient_b: f64,
    /// Sun disc luminance, cd/m² (the real sun is ~1.6e9).
    #[arg(long, default_value_t = 1.6e9)]
    pub sun_luminance: f64,
    /// Sun disc angular radius, degrees.
    #[arg(long, default_value_t = SUN_RADIUS_DEG)]
    pub sun_radius_deg: f64,
    /// Sun zenith angle, degrees (also the CIE skies' sun).
    #[arg(long, default_value_t = 40.0)]
    pub sun_zenith_deg: f64,
    /// Sun azimuth = the yaw of a camera looking at it, degrees (default: in the first
    /// default frame's view, 20° above its centre).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub sun_azimuth_deg: f64,
    /// CIE skies: zenith luminance, cd/m².
    #[arg(long, default_value_t = 6000.0)]
    pub zenith_luminance: f64,
    /// CIE skies: ground luminance below the horizon, cd/m².
    #[arg(long, default_value_t = 1000.0)]
    pub ground_luminance: f64,
}

impl SceneArgs {
    /// The scene the flags describe.
    pub fn source(&self) -> anyhow::Result<SceneSource> {
        if let Some(path) = &self.hdri {
            let lux = self.lux.context("--hdri needs --lux (its true illuminance in lx)")?;
            return Ok(SceneSource::Hdri { path: path.clone(), lux });
        }
        let cie = |sky_type| {
            Scene::Cie(CieSky {
                sky_type,
                zenith_luminance: self.zenith_luminance,
                sun_zenith_deg: self.sun_zenith_deg,
                sun_azimuth_deg: self.sun_azimuth_deg,
                ground_luminance: self.ground_luminance,
            })
        };
        Ok(SceneSource::Analytic(match self.scene.as_str() {
            "uniform" => Scene::Uniform { luminance: self.luminance },
            "gradient" => Scene::Gradient { a: self.gradient_a, b: self.gradient_b },
            "cie-overcast" => cie(CieSky::OVERCAST),
            "cie-clear" => cie(CieSky::CLEAR),
            _ => Scene::Sun {
                sky_luminance: self.luminance,
                sun: SunDisc {
                    radius_deg: self.sun_radius_deg,
                    luminance: self.sun_luminance,
                    zenith_deg: self.sun_zenith_deg,
                    azimuth_deg: self.sun_azimuth_deg,
                },
            },
        }))
    }
}
