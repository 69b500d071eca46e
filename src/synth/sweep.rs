//! Stability and speed-vs-accuracy sweeps of the upper-hemisphere illuminance methods against
//! the analytic scenes' exact values (`luxcheck sweep`).
//!
//! Methods ([`SweepMethod`]): the three [`IlluminanceMethod`]s plus `exact` after a 2×2 or 4×4
//! box downsampling of the panorama (plain pixel means, as an image resizer does).
//!
//! What is evaluated:
//! * **size** (8 … 16384 rows) — *row-only*: every scene's per-row sums Σ_k L(j, k) are
//!   computed in f64 ([`Scene::row_sums`]) and weighted with each method's row weights, so a
//!   16384 × 32768 panorama is never stored. Box downsampling of constant rows is the mean of
//!   `factor` consecutive row sums (÷ factor for the narrower width). The sun scene is swept to
//!   4096 rows (its coverage list grows with the disc's pixel count).
//! * **sun size / sun elevation** — row-only as above, at 1024 rows (and an odd 1025 for the
//!   elevation sweep, where a horizon row straddles), with the sun rendered by exact coverage and
//!   by naive point sampling (`*_point_sampled` methods = `exact` of the point-sampled panorama).
//! * **noise** — full f32 panoramas (256 rows) with seeded multiplicative Gaussian noise.
//! * **clipping** — the sun scene's f32 panorama clipped at a plateau before integration.
//! * **speed vs accuracy** — full f32 panoramas (256 … 2048 rows) of the sun scene, timing
//!   [`upper_hemisphere_illuminance`] (plus the downsampling for the downsampled methods, and
//!   separately without it, `exact_on_stored_mip_Nx`, as when a file already holds that mip
//!   level): median of `repeats` runs.
//!
//! A result *fails* when |relative error| > 1 %, when it is not finite, or (size sweep) when
//! the error grows with resolution by more than 1.5× above a 1e-12 noise floor ("not monotone").

use std::time::Instant;

use ndarray::{Array3, Axis};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

use super::scenes::{CieSky, Scene, SunDisc, SunRendering};
use super::SynthError;
use crate::photometry::hemisphere::upper_hemisphere_illuminance;
use crate::{Colourspace, IlluminanceMethod};

/// Relative error above which a method is marked as failing.
pub const FAIL_THRESHOLD: f64 = 0.01;

/// A method in the sweeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum SweepMethod {
    /// An illuminance method on the panorama as rendered.
    Direct(IlluminanceMethod),
    /// `exact` after an n × n box downsampling.
    ExactDownsampled(usize),
    /// `exact` of the panorama whose sun was point-sampled.
    ExactPointSampledSun,
}

impl SweepMethod {
    /// The methods of the size and speed sweeps.
    pub const STANDARD: [SweepMethod; 5] = [
        Self::Direct(IlluminanceMethod::Lagarde2016),
        Self::Direct(IlluminanceMethod::Exact),
        Self::Direct(IlluminanceMethod::PixelCentre),
        Self::ExactDownsampled(2),
        Self::ExactDownsampled(4),
    ];

    /// Name in CSVs and charts.
    pub fn name(self) -> String {
        match self {
            Self::Direct(m) => m.name().to_string(),
            Self::ExactDownsampled(n) => format!("exact_downsampled_{n}x"),
            Self::ExactPointSampledSun => "exact_point_sampled_sun".into(),
        }
    }
}

/// One result row of a stability sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepRow {
    /// Which sweep: size, sun_size, sun_elevation, noise, clipping.
    pub sweep: String,
    /// Scene name.
    pub scene: String,
    /// Panorama height, rows.
    pub height: usize,
    /// Name of the swept parameter.
    pub parameter: String,
    /// Its value.
    pub value: f64,
    /// Method name.
    pub method: String,
    /// The method's E, lx.
    pub lux: f64,
    /// The exact E, lx.
    pub exact_lux: f64,
    /// lux / exact − 1.
    pub relative_error: f64,
    /// Whether the method fails here.
    pub fails: bool,
    /// Why (empty when it does not fail).
    pub reason: String,
}

/// One point of the speed-vs-accuracy sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpeedRow {
    /// Method name.
    pub method: String,
    /// Panorama height, rows.
    pub height: usize,
    /// Median wall time of one evaluation, s.
    pub median_seconds: f64,
    /// Repeats timed.
    pub repeats: usize,
    /// |relative error| against the exact E.
    pub abs_relative_error: f64,
    /// Median time relative to `exact` at the same height, measured in the same run.
    pub time_vs_exact: f64,
}

/// Sweep settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepConfig {
    /// Heights of the size sweep.
    pub heights: Vec<usize>,
    /// Largest height of the sun scene in the size sweep.
    pub sun_max_height: usize,
    /// Sun radii, degrees.
    pub sun_radii_deg: Vec<f64>,
    /// Sun elevations, degrees (negative = centre below the horizon).
    pub sun_elevations_deg: Vec<f64>,
    /// Relative noise levels.
    pub noise_levels: Vec<f64>,
    /// Clipping plateaus, cd/m².
    pub clip_levels: Vec<f64>,
    /// Heights of the speed sweep.
    pub speed_heights: Vec<usize>,
    /// Timed repeats per point.
    pub repeats: usize,
    /// Seed of the noise sweep.
    pub seed: u64,
}

impl Default for SweepConfig {
    fn default() -> Self {
        Self {
            heights: (3..=14).map(|k| 1usize << k).collect(),
            sun_max_height: 4096,
            sun_radii_deg: vec![0.05, 0.1, 0.2666, 0.5, 1.0, 2.0, 5.0],
            sun_elevations_deg: vec![-0.5, -0.2666, -0.1, 0.0, 0.1, 0.2666, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 45.0, 60.0, 75.0, 90.0],
            noise_levels: vec![0.0, 1e-3, 1e-2, 0.05, 0.1, 0.3],
            clip_levels: vec![f64::INFINITY, 1e9, 3e8, 1e8, 1e7, 1e6, 1e5, 2e4],
            speed_heights: vec![256, 512, 1024, 2048],
            repeats: 7,
            seed: 1,
        }
    }
}

impl SweepConfig {
    /// A small configuration for tests (seconds in debug builds).
    pub fn quick() -> Self {
        Self {
            heights: vec![8, 16, 64, 256, 1024, 16384],
            sun_max_height: 256,
            sun_radii_deg: vec![0.05, 0.2666, 2.0],
            sun_elevations_deg: vec![-0.1, 0.0, 0.5, 30.0],
            noise_levels: vec![0.0, 0.1],
            clip_levels: vec![f64::INFINITY, 1e6],
            speed_heights: vec![64, 128],
            repeats: 3,
            seed: 1,
        }
    }
}

/// The sky + sun scene of the sweeps: 5000 cd/m² sky, the real sun (1.6e9 cd/m²).
pub fn sun_scene(radius_deg: f64, zenith_deg: f64) -> Scene {
    Scene::Sun {
        sky_luminance: 5000.0,
        sun: SunDisc {
            radius_deg,
            luminance: 1.6e9,
            zenith_deg,
            azimuth_deg: 17.0,
        },
    }
}

/// The scenes of the size sweep.
pub fn size_scenes() -> Vec<Scene> {
    vec![
        Scene::Uniform { luminance: 5000.0 },
        Scene::Gradient { a: 3000.0, b: 2000.0 },
        Scene::Cie(CieSky {
            sky_type: CieSky::OVERCAST,
            zenith_luminance: 6000.0,
            sun_zenith_deg: 40.0,
            sun_azimuth_deg: 0.0,
            ground_luminance: 1000.0,
        }),
        sun_scene(super::scenes::SUN_RADIUS_DEG, 45.0),
    ]
}

/// E of a panorama given only its per-row sums (width 2h implied), by `method`
/// (NaN when a downsampled panorama would have fewer than 2 rows).
pub fn row_only_illuminance(row_sums: &[f64], method: SweepMethod) -> f64 {
    let h = row_sums.len();
    let weighted = |m: IlluminanceMethod, sums: &[f64]| -> f64 {
        let n = sums.len();
        m.row_weights(n, 2 * n).iter().zip(sums).map(|(w, s)| w * s).sum()
    };
    match method {
        SweepMethod::Direct(m) => weighted(m, row_sums),
        SweepMethod::ExactPointSampledSun => weighted(IlluminanceMethod::Exact, row_sums),
        SweepMethod::ExactDownsampled(n) if h / n >= 2 => {
            // Each output pixel is the mean of n×n inputs: output row sum = Σ input row sums / n².
            let sums: Vec<f64> = (0..h / n).map(|i| row_sums[i * n..(i + 1) * n].iter().sum::<f64>() / (n * n) as f64).collect();
            weighted(IlluminanceMethod::Exact, &sums)
        }
        SweepMethod::ExactDownsampled(_) => f64::NAN,
    }
}

/// n × n box downsampling of an (h, w, 3) panorama (pixel means, accumulated in f64);
/// trailing rows/columns that do not fill a block are dropped.
pub fn box_downsample(pixels: &Array3<f32>, n: usize) -> Array3<f32> {
    let (h, w, c) = pixels.dim();
    let (hn, wn) = (h / n, w / n);
    let mut out = Array3::<f32>::zeros((hn, wn, c));
    use rayon::prelude::*;
    let inv = 1.0 / (n * n) as f64;
    let standard = pixels.as_standard_layout();
    let src = standard.as_slice().unwrap_or(&[]);
    let stride = w * c;
    out.axis_iter_mut(Axis(0)).into_par_iter().enumerate().for_each(|(i, mut row)| {
        let mut acc = vec![0.0f64; wn * c];
        for a in 0..n {
            let line = &src[(i * n + a) * stride..(i * n + a + 1) * stride];
            for (k, block) in line[..wn * n * c].chunks_exact(n * c).enumerate() {
                let dst = &mut acc[k * c..(k + 1) * c];
                for px in block.chunks_exact(c) {
                    for (d, &v) in dst.iter_mut().zip(px) {
                        *d += v as f64;
                    }
                }
            }
        }
        for (dst, v) in row.iter_mut().zip(&acc) {
            *dst = (v * inv) as f32;
        }
    });
    out
}

/// E of a stored panorama by `method` (downsampling first where the method says so).
pub fn image_illuminance(pixels: &Array3<f32>, method: SweepMethod) -> Result<f64, SynthError> {
    let weights = Colourspace::Srgb.luminance_weights();
    Ok(match method {
        SweepMethod::Direct(m) => upper_hemisphere_illuminance(pixels.view(), weights, m)?,
        SweepMethod::ExactDownsampled(n) => {
            let small = box_downsample(pixels, n);
            upper_hemisphere_illuminance(small.view(), weights, IlluminanceMethod::Exact)?
        }
        SweepMethod::ExactPointSampledSun => upper_hemisphere_illuminance(pixels.view(), weights, IlluminanceMethod::Exact)?,
    })
}

fn judge(relative_error: f64) -> (bool, String) {
    if !relative_error.is_finite() {
        (true, "non-finite result".into())
    } else if relative_error.abs() > FAIL_THRESHOLD {
        (true, format!("error {:+.3} % > 1 %", 100.0 * relative_error))
    } else {
        (false, String::new())
    }
}

#[allow(clippy::too_many_arguments)]
fn row(sweep: &str, scene: &Scene, height: usize, parameter: &str, value: f64, method: SweepMethod, lux: f64, exact: f64) -> SweepRow {
    let relative_error = lux / exact - 1.0;
    let (fails, reason) = judge(relative_error);
    SweepRow {
        sweep: sweep.into(),
        scene: scene.name(),
        height,
        parameter: parameter.into(),
        value,
        method: method.name(),
        lux,
        exact_lux: exact,
        relative_error,
        fails,
        reason,
    }
}

/// Error of each method vs panorama height (row-only evaluation).
pub fn size_sweep(config: &SweepConfig) -> Result<Vec<SweepRow>, SynthError> {
    let mut rows = Vec::new();
    for scene in size_scenes() {
        let exact = scene.exact_illuminance().lux;
        let is_sun = matches!(scene, Scene::Sun { .. });
        let mut scene_rows: Vec<SweepRow> = Vec::new();
        for &h in &config.heights {
            if is_sun && h > config.sun_max_height {
                continue;
            }
            let sums = scene.row_sums(h, SunRendering::Coverage)?;
            for method in SweepMethod::STANDARD {
                if let SweepMethod::ExactDownsampled(n) = method {
                    if h / n < 2 {
                        continue;
                    }
                }
                let lux = row_only_illuminance(&sums, method);
                scene_rows.push(row("size", &scene, h, "height", h as f64, method, lux, exact));
            }
        }
        mark_non_monotone(&mut scene_rows);
        rows.extend(scene_rows);
    }
    Ok(rows)
}

/// Marks rows whose |error| grew by more than 1.5× from the previous (smaller) height of the
/// same method, above a 1e-12 floor (rounding noise).
fn mark_non_monotone(rows: &mut [SweepRow]) {
    let mut last: std::collections::HashMap<String, f64> = Default::default();
    for r in rows.iter_mut() {
        let err = r.relative_error.abs();
        if let Some(&prev) = last.get(&r.method) {
            if err > 1e-12 && err > 1.5 * prev && !r.fails {
                r.fails = true;
                r.reason = format!("not monotone: |error| grew from {prev:.2e} to {err:.2e} with resolution");
            }
        }
        last.insert(r.method.clone(), err);
    }
}

/// Error vs sun angular radius at 1024 rows, sun at 45° zenith.
pub fn sun_size_sweep(config: &SweepConfig) -> Result<Vec<SweepRow>, SynthError> {
    let h = 1024;
    let mut rows = Vec::new();
    for &r in &config.sun_radii_deg {
        let scene = sun_scene(r, 45.0);
        let exact = scene.exact_illuminance().lux;
        let sums = scene.row_sums(h, SunRendering::Coverage)?;
        for method in SweepMethod::STANDARD {
            rows.push(row("sun_size", &scene, h, "sun_radius_deg", r, method, row_only_illuminance(&sums, method), exact));
        }
        let point = scene.row_sums(h, SunRendering::PointSampled)?;
        let m = SweepMethod::ExactPointSampledSun;
        rows.push(row("sun_size", &scene, h, "sun_radius_deg", r, m, row_only_illuminance(&point, m), exact));
    }
    Ok(rows)
}

/// Error vs sun elevation (90° − zenith) at 1024 and 1025 rows, real sun size.
pub fn sun_elevation_sweep(config: &SweepConfig) -> Result<Vec<SweepRow>, SynthError> {
    let mut rows = Vec::new();
    for h in [1024usize, 1025] {
        for &el in &config.sun_elevations_deg {
            let scene = sun_scene(super::scenes::SUN_RADIUS_DEG, 90.0 - el);
            let exact = scene.exact_illuminance().lux;
            let sums = scene.row_sums(h, SunRendering::Coverage)?;
            for method in SweepMethod::STANDARD {
                rows.push(row("sun_elevation", &scene, h, "sun_elevation_deg", el, method, row_only_illuminance(&sums, method), exact));
            }
            let point = scene.row_sums(h, SunRendering::PointSampled)?;
            let m = SweepMethod::ExactPointSampledSun;
            rows.push(row("sun_elevation", &scene, h, "sun_elevation_deg", el, m, row_only_illuminance(&point, m), exact));
        }
    }
    Ok(rows)
}

/// Error vs multiplicative Gaussian pixel noise (σ relative), gradient sky, 256 rows, seeded.
pub fn noise_sweep(config: &SweepConfig) -> Result<Vec<SweepRow>, SynthError> {
    let h = 256;
    let scene = Scene::Gradient { a: 3000.0, b: 2000.0 };
    let exact = scene.exact_illuminance().lux;
    let clean = scene.render(h)?;
    let mut rows = Vec::new();
    for &sigma in &config.noise_levels {
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let mut px = clean.pixels.clone();
        for v in px.iter_mut() {
            let z: f64 = StandardNormal.sample(&mut rng);
            *v = (*v as f64 * (1.0 + sigma * z)) as f32;
        }
        for method in SweepMethod::STANDARD {
            rows.push(row("noise", &scene, h, "relative_noise_sigma", sigma, method, image_illuminance(&px, method)?, exact));
        }
    }
    Ok(rows)
}

/// Error vs HDRI clipping plateau (cd/m²): sun scene at 512 rows clipped before integration.
pub fn clipping_sweep(config: &SweepConfig) -> Result<Vec<SweepRow>, SynthError> {
    let h = 512;
    let scene = sun_scene(super::scenes::SUN_RADIUS_DEG, 45.0);
    let exact = scene.exact_illuminance().lux;
    let img = scene.render(h)?;
    let mut rows = Vec::new();
    for &plateau in &config.clip_levels {
        let px = img.pixels.mapv(|v| if (v as f64) > plateau { plateau as f32 } else { v });
        for method in SweepMethod::STANDARD {
            rows.push(row("clipping", &scene, h, "clip_plateau_cd_m2", plateau, method, image_illuminance(&px, method)?, exact));
        }
    }
    Ok(rows)
}

/// Median wall time and |error| per method and height on full f32 panoramas of the sun scene.
pub fn speed_accuracy_sweep(config: &SweepConfig, progress: &dyn Fn(&str)) -> Result<Vec<SpeedRow>, SynthError> {
    let scene = sun_scene(super::scenes::SUN_RADIUS_DEG, 45.0);
    let exact = scene.exact_illuminance().lux;
    let mut out = Vec::new();
    for &h in &config.speed_heights {
        progress(&format!("speed vs accuracy: {h} rows"));
        let img = scene.render(h)?;
        let mut results = Vec::new();
        let time = |f: &dyn Fn() -> Result<f64, SynthError>| -> Result<(f64, f64), SynthError> {
            let mut times = Vec::with_capacity(config.repeats);
            let mut lux = f64::NAN;
            for _ in 0..config.repeats.max(1) {
                let start = Instant::now();
                lux = std::hint::black_box(f()?);
                times.push(start.elapsed().as_secs_f64());
            }
            times.sort_by(f64::total_cmp);
            Ok((times[times.len() / 2], lux))
        };
        for method in SweepMethod::STANDARD {
            let (t, lux) = time(&|| image_illuminance(&img.pixels, method))?;
            results.push((method.name(), t, (lux / exact - 1.0).abs()));
            if let SweepMethod::ExactDownsampled(n) = method {
                // The same integral when the file already stores that mip level (tiled,
                // mip-mapped EXR): only the integration of the small image is timed.
                let small = box_downsample(&img.pixels, n);
                let (t, lux) = time(&|| image_illuminance(&small, SweepMethod::Direct(IlluminanceMethod::Exact)))?;
                results.push((format!("exact_on_stored_mip_{n}x"), t, (lux / exact - 1.0).abs()));
            }
        }
        let exact_time = results
            .iter()
            .find(|r| r.0 == "exact")
            .map_or(f64::NAN, |r| r.1);
        for (method, t, err) in results {
            out.push(SpeedRow {
                method,
                height: h,
                median_seconds: t,
                repeats: config.repeats.max(1),
                abs_relative_error: err,
                time_vs_exact: t / exact_time,
            });
        }
    }
    Ok(out)
}

/// Every stability sweep, in order.
pub fn stability_sweeps(config: &SweepConfig, progress: &dyn Fn(&str)) -> Result<Vec<SweepRow>, SynthError> {
    let mut rows = Vec::new();
    progress("size sweep");
    rows.extend(size_sweep(config)?);
    progress("sun size sweep");
    rows.extend(sun_size_sweep(config)?);
    progress("sun elevation sweep");
    rows.extend(sun_elevation_sweep(config)?);
    progress("noise sweep");
    rows.extend(noise_sweep(config)?);
    progress("clipping sweep");
    rows.extend(clipping_sweep(config)?);
    Ok(rows)
}

/// Writes the sweep's tables into `dir`: `stability.csv` (one [`SweepRow`] a line) and, when
/// timed, `speed_accuracy.csv` ([`SpeedRow`]), atomically. Returns the names written.
pub fn write_sweep_csv(dir: &std::path::Path, rows: &[SweepRow], speed: &[SpeedRow]) -> Result<Vec<String>, SynthError> {
    write_csv(&dir.join("stability.csv"), rows)?;
    let mut files = vec!["stability.csv".to_string()];
    if !speed.is_empty() {
        write_csv(&dir.join("speed_accuracy.csv"), speed)?;
        files.push("speed_accuracy.csv".into());
    }
    Ok(files)
}

/// Writes [`findings_markdown`] as `findings.md` into `dir`, atomically; returns its name.
pub fn write_findings(dir: &std::path::Path, rows: &[SweepRow], speed: &[SpeedRow]) -> Result<String, SynthError> {
    let path = dir.join("findings.md");
    crate::util::atomic_write_bytes(&path, findings_markdown(rows, speed).as_bytes())
        .map_err(|e| SynthError::File { path, message: format!("cannot write: {e}") })?;
    Ok("findings.md".into())
}

/// How many stability rows fail ([`FAIL_THRESHOLD`]) per method.
pub fn failures_by_method(rows: &[SweepRow]) -> std::collections::BTreeMap<String, usize> {
    let mut failures = std::collections::BTreeMap::new();
    for r in rows.iter().filter(|r| r.fails) {
        *failures.entry(r.method.clone()).or_insert(0) += 1;
    }
    failures
}

fn write_csv<T: Serialize>(path: &std::path::Path, rows: &[T]) -> Result<(), SynthError> {
    let failed = |message: String| SynthError::File { path: path.to_path_buf(), message };
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| failed(format!("serialising a row: {e}")))?;
    }
    let bytes = w.into_inner().map_err(|e| failed(e.to_string()))?;
    crate::util::atomic_write_bytes(path, &bytes).map_err(|e| failed(format!("cannot write: {e}")))
}


/// A markdown summary of where each method failed and why, with the numbers behind the
/// expected findings (lagarde2016's ~1/h bias and horizon row, point-sampled suns).
pub fn findings_markdown(rows: &[SweepRow], speed: &[SpeedRow]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "# Illuminance method stability: findings\n");
    let _ = writeln!(
        s,
        "Generated by `luxcheck sweep`. A method *fails* where |relative error| > 1 %, the result is \
         not finite, or (size sweep) the error grows with resolution. Errors are against each \
         scene's exact E (closed form or graded Gauss–Legendre).\n"
    );
    let mut sweeps: Vec<&str> = rows.iter().map(|r| r.sweep.as_str()).collect();
    sweeps.dedup();
    for sweep in sweeps {
        let _ = writeln!(s, "## {sweep}\n");
        let _ = writeln!(s, "| scene | method | rows | failures | worst |error| | at | first failure |");
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        let mut keys: Vec<(String, String)> = Vec::new();
        for r in rows.iter().filter(|r| r.sweep == sweep) {
            let k = (r.scene.clone(), r.method.clone());
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
        for (scene, method) in keys {
            let sel: Vec<&SweepRow> = rows.iter().filter(|r| r.sweep == sweep && r.scene == scene && r.method == method).collect();
            let worst = sel
                .iter()
                .max_by(|a, b| {
                    let ea = if a.relative_error.is_finite() { a.relative_error.abs() } else { f64::INFINITY };
                    let eb = if b.relative_error.is_finite() { b.relative_error.abs() } else { f64::INFINITY };
                    ea.total_cmp(&eb)
                })
                .copied();
            let fails: Vec<&&SweepRow> = sel.iter().filter(|r| r.fails).collect();
            let first = fails
                .first()
                .map_or("—".to_string(), |r| format!("{} = {} (h = {}): {}", r.parameter, r.value, r.height, r.reason));
            if let Some(w) = worst {
                let _ = writeln!(
                    s,
                    "| {scene} | {method} | {} | {} | {:.3e} | {} = {} (h = {}) | {first} |",
                    sel.len(),
                    fails.len(),
                    w.relative_error.abs(),
                    w.parameter,
                    w.value,
                    w.height
                );
            }
        }
        let _ = writeln!(s);
    }
    // Expected findings, confirmed or refuted with numbers.
    let _ = writeln!(s, "## Expected findings\n");
    let lag: Vec<&SweepRow> = rows
        .iter()
        .filter(|r| r.sweep == "size" && r.scene == "uniform" && r.method == "lagarde2016")
        .collect();
    if !lag.is_empty() {
        let _ = writeln!(s, "**lagarde2016 is biased low ~1/h** (uniform sky; error × h should be ≈ constant):\n");
        let _ = writeln!(s, "| h | relative error | error × h |");
        let _ = writeln!(s, "|---|---|---|");
        for r in &lag {
            let _ = writeln!(s, "| {} | {:+.4e} | {:+.3} |", r.height, r.relative_error, r.relative_error * r.height as f64);
        }
        let _ = writeln!(s);
    }
    let horizon = |h: usize, method: &str, el: f64| {
        rows.iter()
            .find(|r| r.sweep == "sun_elevation" && r.height == h && r.method == method && r.value == el)
            .map(|r| r.relative_error)
    };
    let _ = writeln!(s, "**Sun at the horizon** (elevation 0°, disc straddling; relative error of E):\n");
    let _ = writeln!(s, "| method | h = 1024 | h = 1025 (odd: a horizon row) |");
    let _ = writeln!(s, "|---|---|---|");
    for m in ["lagarde2016", "exact", "pixel_centre", "exact_downsampled_2x", "exact_point_sampled_sun"] {
        let f = |v: Option<f64>| v.map_or("—".into(), |e| format!("{:+.3e}", e));
        let _ = writeln!(s, "| {m} | {} | {} |", f(horizon(1024, m, 0.0)), f(horizon(1025, m, 0.0)));
    }
    let _ = writeln!(s);
    let pts: Vec<&SweepRow> = rows.iter().filter(|r| r.sweep == "sun_size" && r.method == "exact_point_sampled_sun").collect();
    if !pts.is_empty() {
        let _ = writeln!(s, "**Point-sampled sun** (h = 1024, pixel = 0.176°; `exact` of a panorama whose sun pixels are all-or-nothing by their centre):\n");
        let _ = writeln!(s, "| sun radius (°) | relative error |");
        let _ = writeln!(s, "|---|---|");
        for r in pts {
            let _ = writeln!(s, "| {} | {:+.4e} |", r.value, r.relative_error);
        }
        let _ = writeln!(s);
    }
    if !speed.is_empty() {
        let _ = writeln!(s, "## Speed vs accuracy (sun scene, full f32 panoramas)\n");
        let _ = writeln!(s, "| method | h | median time (ms) | time / exact | |relative error| |");
        let _ = writeln!(s, "|---|---|---|---|---|");
        for r in speed {
            let _ = writeln!(s, "| {} | {} | {:.3} | {:.2} | {:.3e} |", r.method, r.height, 1e3 * r.median_seconds, r.time_vs_exact, r.abs_relative_error);
        }
    }
    s
}
