//! Real cameras and lenses from the lensfun database: camera crop factors (→ sensor sizes) and
//! per-lens vignetting and distortion profiles, interpolated as lensfun does.
//!
//! Inputs: a folder of lensfun XML files (Debian's `liblensfun-data-v1` installs them under
//! `/usr/share/lensfun/version_1`; see [`Database::locate`] for the search order). Outputs:
//! [`Camera`] (crop factor, [`Camera::sensor_size`]), [`Lens`] with
//! [`Lens::vignetting_at`] → [`Vignetting`] (a per-pixel factor) and [`Lens::distortion_at`] →
//! [`Distortion`] (placed on an image it is a [`crate::geometry::FrameDistortion`], which the
//! view render bends rays with).
//!
//! # References
//! * lensfun manual (lensfun 0.3.4 `docs/manual-main.txt`): "Database file format",
//!   "Declaring cameras", "Declaring lenses", "Lens calibration data format", "How database
//!   files are found and loaded", "How the corrections work".
//! * lensfun 0.3.4 sources, for the rules the manual leaves out: `libs/lensfun/database.cpp`
//!   (element rules, `FindCameras`, `FindCamerasExt`, `FindLenses`), `lens.cpp`
//!   (`GuessParameters`, `InterpolateDistortion`, `InterpolateVignetting`,
//!   `_lf_lens_compare_score`), `auxfun.cpp` (`_lf_strcmp`, `lfFuzzyStrCmp`, `_lf_interpolate`),
//!   `modifier.cpp` (coordinate systems), `mod-color.cpp` (vignetting radius).
//!   The facts are re-stated in each function's doc; no code is copied.
//! * The database is CC BY-SA 3.0 (lensfun `data/COPYING.CC_BY-SA_3.0`); luxcheck reads the
//!   installed copy and ships none of it (docs/reference/lenses.md).
//!
//! Tested against lensfun's C library through lensfunpy (`scripts/crosscheck_lensfun.py`:
//! vignetting factors to 1e-6 relative, distorted coordinates to 1e-3 px), and in
//! `tests/lens_*.rs`.

use std::path::{Path, PathBuf};

use crate::geometry::RadialModel;

mod names;
mod profile;
mod xml;

pub use names::{compare_names, fuzzy_score, fuzzy_score_words, fuzzy_words, normalise_name, parse_lens_name, same_name};
pub use profile::{sensor_size_from_crop, Distortion, SensorSize, Vignetting};
pub use xml::MAX_DATABASE_VERSION;

/// The environment variable naming a lensfun database folder (after an explicit folder, before
/// lensfun's standard paths).
pub const ENV_LENSFUN_DB: &str = "LUXCHECK_LENSFUN_DB";

/// Errors reading the database; each names the file (and line) and what was expected.
#[derive(Debug, thiserror::Error)]
pub enum LensError {
    /// A file that is not well-formed XML, or an element lensfun would refuse.
    #[error("{}:{line}:{column}: {message}", file.display())]
    Xml {
        /// The database file.
        file: PathBuf,
        /// 1-based line.
        line: u32,
        /// 1-based column.
        column: u32,
        /// What was wrong and what was expected.
        message: String,
    },
    /// A file or folder that cannot be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// No database folder was found.
    #[error("no lensfun database found: looked in {searched}; install Debian's liblensfun-data-v1, or give --lensfun-db DIR or ${ENV_LENSFUN_DB}")]
    NotFound {
        /// The folders looked in, in order.
        searched: String,
    },
    /// A folder given explicitly that holds no database.
    #[error("{}: {what}: expected a folder of lensfun *.xml files", path.display())]
    BadFolder {
        /// The folder.
        path: PathBuf,
        /// Where it was given (`--lensfun-db`, `$LUXCHECK_LENSFUN_DB`).
        what: &'static str,
    },
}

/// A lens mount and the mounts whose lenses fit it (`<mount>`).
#[derive(Debug, Clone, PartialEq)]
pub struct Mount {
    /// The mount's name.
    pub name: String,
    /// Mounts whose lenses fit on this one (one-way, not transitive).
    pub compat: Vec<String>,
}

/// A camera body (`<camera>`).
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Maker exactly as EXIF writes it (the `<maker>` without `lang`).
    pub maker: String,
    /// Translated or short makers (`<maker lang="en">Nikon</maker>`).
    pub maker_translations: Vec<String>,
    /// Model exactly as EXIF writes it.
    pub model: String,
    /// Translated or short models.
    pub model_translations: Vec<String>,
    /// Variant (e.g. an aspect ratio), if any.
    pub variant: Option<String>,
    /// The body's lens mount.
    pub mount: String,
    /// Ratio of the 36×24 mm diagonal to the sensor's diagonal.
    pub crop_factor: f64,
}

/// Projection type of a lens (`<type>`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LensType {
    /// `rectilinear` (the default).
    Rectilinear,
    /// `fisheye` (equidistant).
    Fisheye,
    /// `panoramic` (cylindrical).
    Panoramic,
    /// `equirectangular`.
    Equirectangular,
    /// `orthographic` fisheye.
    Orthographic,
    /// `stereographic` fisheye.
    Stereographic,
    /// `equisolid` fisheye.
    Equisolid,
    /// `fisheye_thoby`.
    FisheyeThoby,
}

impl LensType {
    /// The type of a `<type>` text (case-insensitive), as lensfun's parser accepts it.
    pub fn from_name(s: &str) -> Option<Self> {
        Some(match normalise_name(s).as_str() {
            "rectilinear" => Self::Rectilinear,
            "fisheye" => Self::Fisheye,
            "panoramic" => Self::Panoramic,
            "equirectangular" => Self::Equirectangular,
            "orthographic" => Self::Orthographic,
            "stereographic" => Self::Stereographic,
            "equisolid" => Self::Equisolid,
            "fisheye_thoby" => Self::FisheyeThoby,
            _ => return None,
        })
    }
}

/// One `<distortion>` calibration: the model at one focal length (`None`: `model="none"`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DistortionCalibration {
    /// Focal length, mm.
    pub focal_mm: f64,
    /// The model and its coefficients.
    pub model: Option<RadialModel>,
}

/// One `<vignetting>` calibration: the pa model's k1, k2, k3 at one focal length, f-number and
/// focus distance (`pa: None`: `model="none"`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VignettingCalibration {
    /// Focal length, mm.
    pub focal_mm: f64,
    /// f-number.
    pub f_number: f64,
    /// Focus distance, m.
    pub distance_m: f64,
    /// k1, k2, k3 of `1 + k1 r² + k2 r⁴ + k3 r⁶`.
    pub pa: Option<[f64; 3]>,
}

/// A lens (`<lens>`) with its calibrations.
#[derive(Debug, Clone, PartialEq)]
pub struct Lens {
    /// Maker.
    pub maker: String,
    /// Model, as EXIF lens-model tags write it.
    pub model: String,
    /// Translated models.
    pub model_translations: Vec<String>,
    /// Mounts the lens is made for.
    pub mounts: Vec<String>,
    /// Crop factor of the camera the calibration was made on.
    pub crop_factor: f64,
    /// Aspect ratio (long / short side) of that camera (default 1.5).
    pub aspect_ratio: f64,
    /// Optical-centre offset (x, y), in units where the shorter image side is 2.
    pub centre: (f64, f64),
    /// Projection type.
    pub lens_type: LensType,
    /// Shortest focal length, mm (given, or guessed as lensfun does, see `guess_parameters`).
    pub min_focal_mm: f64,
    /// Longest focal length, mm.
    pub max_focal_mm: f64,
    /// Smallest f-number (0: unknown).
    pub min_aperture: f64,
    /// Largest f-number (0: unknown).
    pub max_aperture: f64,
    /// Distortion calibrations, in file order.
    pub distortion: Vec<DistortionCalibration>,
    /// Vignetting calibrations, in file order.
    pub vignetting: Vec<VignettingCalibration>,
    /// Focal lengths of the calibrations luxcheck does not apply (TCA, crop, field of view,
    /// real focal length), for the focal range.
    pub other_calibration_focals: Vec<f64>,
}

/// Whether a lens name contains "adapter", "reducer", "booster", "extender" or "converter"
/// (case-sensitive, as lensfun 0.3.4's `lfLens::GuessParameters` tests with `strstr`): the focal
/// length and f-number written in such a name are the main lens's, not the combination's, so
/// lensfun does not parse them.
fn names_an_accessory(model: &str) -> bool {
    ["adapter", "reducer", "booster", "extender", "converter"].iter().any(|w| model.contains(w))
}

impl Lens {
    /// lensfun's `lfLens::GuessParameters`: fills the focal range and f-number range the file
    /// did not give, first from the model name ([`parse_lens_name`], skipped for adapters,
    /// reducers, boosters, extenders and converters), widened by the focal lengths (and
    /// vignetting f-numbers) of the calibrations; a prime's maximum focal length is its minimum.
    fn guess_parameters(&mut self) {
        let (mut minf, mut maxf, mut mina, mut maxa) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        if self.min_aperture == 0.0 || self.min_focal_mm == 0.0 {
            if !names_an_accessory(&self.model) {
                if let Some((a, b, c)) = parse_lens_name(&self.model) {
                    minf = a.unwrap_or(minf);
                    maxf = b.unwrap_or(maxf);
                    mina = c.unwrap_or(mina);
                }
            }
            let focals = self
                .distortion
                .iter()
                .map(|d| d.focal_mm)
                .chain(self.vignetting.iter().map(|v| v.focal_mm))
                .chain(self.other_calibration_focals.iter().copied());
            for f in focals {
                minf = minf.min(f);
                maxf = maxf.max(f);
            }
            for v in &self.vignetting {
                mina = mina.min(v.f_number);
                maxa = maxa.max(v.f_number);
            }
        }
        if minf.is_finite() && self.min_focal_mm == 0.0 {
            self.min_focal_mm = minf;
        }
        if maxf.is_finite() && self.max_focal_mm == 0.0 {
            self.max_focal_mm = maxf;
        }
        if mina.is_finite() && self.min_aperture == 0.0 {
            self.min_aperture = mina;
        }
        if maxa.is_finite() && self.max_aperture == 0.0 {
            self.max_aperture = maxa;
        }
        if self.max_focal_mm == 0.0 {
            self.max_focal_mm = self.min_focal_mm;
        }
    }

    /// `maker model`, the lens's name for reports.
    pub fn display_name(&self) -> String {
        if self.maker.is_empty() || normalise_name(&self.model).starts_with(&normalise_name(&self.maker)) {
            self.model.clone()
        } else {
            format!("{} {}", self.maker, self.model)
        }
    }
}

/// The loaded database.
#[derive(Debug, Clone, Default)]
pub struct Database {
    /// The folder it was read from (empty for [`Database::from_xml`]).
    pub folder: PathBuf,
    /// The XML files read, sorted by name.
    pub files: Vec<PathBuf>,
    mounts: Vec<Mount>,
    cameras: Vec<Camera>,
    lenses: Vec<Lens>,
}

/// lensfun's standard database folders, in the order luxcheck looks (after an explicit folder
/// and `$LUXCHECK_LENSFUN_DB`): the system folder of Debian's package, a locally built
/// lensfun's, and the user's `lensfun-update-data` folder.
pub fn standard_folders() -> Vec<PathBuf> {
    let mut v = vec![PathBuf::from("/usr/share/lensfun/version_1"), PathBuf::from("/usr/local/share/lensfun/version_1")];
    if let Some(home) = std::env::var_os("HOME") {
        v.push(Path::new(&home).join(".local/share/lensfun/updates/version_1"));
    }
    v
}

fn xml_files(dir: &Path) -> Result<Vec<PathBuf>, LensError> {
    let rd = std::fs::read_dir(dir).map_err(|source| LensError::Io { path: dir.to_path_buf(), source })?;
    let mut files = Vec::new();
    for e in rd {
        let e = e.map_err(|source| LensError::Io { path: dir.to_path_buf(), source })?;
        let p = e.path();
        if p.extension().is_some_and(|x| x == "xml") && p.is_file() {
            files.push(p);
        }
    }
    files.sort();
    Ok(files)
}

/// The database a run looks lenses up in: loaded once per process from [`Database::locate`]`(None)`
/// (so `$LUXCHECK_LENSFUN_DB`, then lensfun's standard folders; `luxcheck run --lensfun-db DIR`
/// sets the variable before the run starts), or why there is none.
pub fn shared_database() -> Result<&'static Database, &'static LensError> {
    static SHARED: std::sync::OnceLock<Result<Database, LensError>> = std::sync::OnceLock::new();
    SHARED.get_or_init(|| Database::open(None)).as_ref()
}

impl Database {
    /// The database folder to read: `explicit` (the `--lensfun-db DIR` argument) if given,
    /// else `$LUXCHECK_LENSFUN_DB` if set, else the first of [`standard_folders`] that holds
    /// `*.xml` files. An explicit folder or variable that holds none is an error, not a
    /// fall-back.
    pub fn locate(explicit: Option<&Path>) -> Result<PathBuf, LensError> {
        let env = std::env::var_os(ENV_LENSFUN_DB).filter(|v| !v.is_empty()).map(PathBuf::from);
        for (given, what) in [(explicit.map(Path::to_path_buf), "--lensfun-db"), (env, "$LUXCHECK_LENSFUN_DB")] {
            if let Some(dir) = given {
                let has_xml = dir.is_dir() && xml_files(&dir).map(|f| !f.is_empty()).unwrap_or(false);
                return if has_xml { Ok(dir) } else { Err(LensError::BadFolder { path: dir, what }) };
            }
        }
        let folders = standard_folders();
        for dir in &folders {
            if dir.is_dir() && xml_files(dir).map(|f| !f.is_empty()).unwrap_or(false) {
                return Ok(dir.clone());
            }
        }
        Err(LensError::NotFound { searched: folders.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ") })
    }

    /// Finds ([`Self::locate`]) and loads the database.
    pub fn open(explicit: Option<&Path>) -> Result<Self, LensError> {
        Self::load_folder(&Self::locate(explicit)?)
    }

    /// Loads every `*.xml` file of `dir` (sorted by name). An entry defined twice (cameras by
    /// maker, model and variant; lenses by maker, model and crop factor; mounts by name) keeps
    /// its later definition, as lensfun's loader does. Any bad file is an error naming it.
    pub fn load_folder(dir: &Path) -> Result<Self, LensError> {
        let files = xml_files(dir)?;
        let mut db = Database { folder: dir.to_path_buf(), ..Default::default() };
        for f in &files {
            let text = std::fs::read_to_string(f).map_err(|source| LensError::Io { path: f.clone(), source })?;
            db.add(xml::parse_file(f, &text)?);
        }
        db.files = files;
        db.sort();
        Ok(db)
    }

    /// A database from XML text (`name` stands for the file in errors).
    pub fn from_xml(name: &Path, text: &str) -> Result<Self, LensError> {
        let mut db = Database::default();
        db.add(xml::parse_file(name, text)?);
        db.sort();
        Ok(db)
    }

    fn add(&mut self, entries: xml::FileEntries) {
        for m in entries.mounts {
            self.mounts.retain(|o| !same_name(&o.name, &m.name));
            self.mounts.push(m);
        }
        for c in entries.cameras {
            self.cameras.retain(|o| !(same_name(&o.maker, &c.maker) && same_name(&o.model, &c.model) && same_name(o.variant.as_deref().unwrap_or(""), c.variant.as_deref().unwrap_or(""))));
            self.cameras.push(c);
        }
        for l in entries.lenses {
            // lensfun's _lf_lens_compare: maker, model, then int((crop − crop') · 100).
            self.lenses.retain(|o| !(same_name(&o.maker, &l.maker) && same_name(&o.model, &l.model) && ((o.crop_factor - l.crop_factor) * 100.0) as i64 == 0));
            self.lenses.push(l);
        }
    }

    fn sort(&mut self) {
        self.cameras.sort_by(|a, b| {
            compare_names(&a.maker, &b.maker)
                .then_with(|| compare_names(&a.model, &b.model))
                .then_with(|| compare_names(a.variant.as_deref().unwrap_or(""), b.variant.as_deref().unwrap_or("")))
        });
        self.lenses.sort_by(|a, b| {
            compare_names(&a.maker, &b.maker)
                .then_with(|| compare_names(&a.model, &b.model))
                .then_with(|| a.crop_factor.total_cmp(&b.crop_factor))
        });
    }

    /// Every camera, sorted by maker and model.
    pub fn cameras(&self) -> &[Camera] {
        &self.cameras
    }

    /// Every lens, sorted by maker and model.
    pub fn lenses(&self) -> &[Lens] {
        &self.lenses
    }

    /// Every mount.
    pub fn mounts(&self) -> &[Mount] {
        &self.mounts
    }

    /// The camera of EXIF `make` and `model`: lensfun's exact search first (`FindCameras`:
    /// case-insensitive, whitespace-normalised equality of maker and model), then its fuzzy
    /// search (`FindCamerasExt` without `LF_SEARCH_LOOSE`, as darktable calls it): every word of
    /// `make` must occur in one of the camera's makers (the EXIF one or a translation such as
    /// `<maker lang="en">Nikon</maker>` — lensfun's only maker aliases) and every word of
    /// `model` in one of its models; the highest summed score wins (the first in the
    /// database's order on a tie).
    pub fn find_camera(&self, make: &str, model: &str) -> Option<&Camera> {
        if let Some(c) = self.cameras.iter().find(|c| same_name(&c.maker, make) && same_name(&c.model, model)) {
            return Some(c);
        }
        let (pm, pmod) = (fuzzy_words(make), fuzzy_words(model));
        let best_of = |names: &mut dyn Iterator<Item = &String>, pattern: &[String]| names.map(|n| fuzzy_score_words(pattern, &fuzzy_words(n), true)).max().unwrap_or(0);
        let mut best: Option<(i32, &Camera)> = None;
        for c in &self.cameras {
            let s1 = if make.trim().is_empty() { 0 } else { best_of(&mut std::iter::once(&c.maker).chain(&c.maker_translations), &pm) };
            if !make.trim().is_empty() && s1 == 0 {
                continue;
            }
            let s2 = if model.trim().is_empty() { 0 } else { best_of(&mut std::iter::once(&c.model).chain(&c.model_translations), &pmod) };
            if !model.trim().is_empty() && s2 == 0 {
                continue;
            }
            if best.map_or(true, |(s, _)| s1 + s2 > s) {
                best = Some((s1 + s2, c));
            }
        }
        best.map(|(_, c)| c)
    }

    /// Mounts whose lenses fit `mount`: its `<compat>` list (lensfun's `_lf_add_compat_mounts`).
    fn compat_mounts(&self, mount: &str) -> Vec<String> {
        self.mounts.iter().find(|m| same_name(&m.name, mount)).map(|m| m.compat.clone()).unwrap_or_default()
    }

    /// Lenses matching the EXIF lens model `model` on `camera` (if known), best first, with
    /// lensfun's score (`FindLenses` → `_lf_lens_compare_score`, default strict word matching):
    /// the lens must fit the camera's mount (+10) or a compatible mount (+9), have been
    /// calibrated on a crop factor no larger than 1/0.96 of the camera's (closer crop factors
    /// score more), agree within 1 % with the focal range and smallest f-number written in
    /// `model` (+10 each; not parsed from an adapter's, extender's or converter's name, as
    /// lensfun's `GuessParameters`), and contain every word of `model` (+40 % of the fuzzy
    /// score).
    pub fn find_lenses(&self, model: &str, camera: Option<&Camera>) -> Vec<(&Lens, i32)> {
        let pattern_words = fuzzy_words(model);
        let (mut pminf, mut pmaxf, mut pmina) = (0.0, 0.0, 0.0);
        // lensfun's `FindLenses` guesses the pattern's parameters with `GuessParameters` too,
        // so an accessory's name (`… + EF 1.4x extender III`) constrains nothing.
        let parsed = if names_an_accessory(model) { None } else { parse_lens_name(model) };
        if let Some((a, b, c)) = parsed {
            pminf = a.unwrap_or(0.0);
            pmaxf = b.unwrap_or(0.0);
            pmina = c.unwrap_or(0.0);
        }
        if pmaxf == 0.0 {
            pmaxf = pminf;
        }
        let crop = camera.map_or(0.0, |c| c.crop_factor);
        let mount = camera.map(|c| c.mount.clone());
        let compat = mount.as_deref().map(|m| self.compat_mounts(m)).unwrap_or_default();
        let compare_num = |a: f64, b: f64| -> i32 {
            if a == 0.0 || b == 0.0 {
                0
            } else {
                let r = a / b;
                if r <= 0.99 || r >= 1.01 {
                    -1
                } else {
                    1
                }
            }
        };
        let mut out: Vec<(&Lens, i32)> = Vec::new();
        'lenses: for l in &self.lenses {
            let mut score = 0;
            if crop > 0.01 && crop < l.crop_factor * 0.96 {
                continue;
            }
            score += if crop >= l.crop_factor * 1.41 {
                2
            } else if crop >= l.crop_factor * 1.31 {
                4
            } else if crop >= l.crop_factor * 1.21 {
                6
            } else if crop >= l.crop_factor * 1.11 {
                8
            } else if crop >= l.crop_factor * 1.01 {
                10
            } else if crop >= l.crop_factor {
                5
            } else if crop >= l.crop_factor * 0.96 {
                3
            } else {
                0
            };
            for (a, b) in [(pminf, l.min_focal_mm), (pmaxf, l.max_focal_mm), (pmina, l.min_aperture)] {
                match compare_num(a, b) {
                    -1 => continue 'lenses,
                    1 => score += 10,
                    _ => {}
                }
            }
            if !l.mounts.is_empty() {
                if let Some(m) = &mount {
                    if l.mounts.iter().any(|lm| same_name(lm, m)) {
                        score += 10;
                    } else if compat.iter().any(|c| l.mounts.iter().any(|lm| same_name(lm, c))) {
                        score += 9;
                    } else {
                        continue;
                    }
                }
            }
            if !pattern_words.is_empty() {
                let s = std::iter::once(&l.model).chain(&l.model_translations).map(|n| fuzzy_score_words(&pattern_words, &fuzzy_words(n), true)).max().unwrap_or(0);
                if s == 0 {
                    continue;
                }
                score += (s * 4 / 10).max(1);
            }
            if score > 0 {
                out.push((l, score));
            }
        }
        out.sort_by(|a, b| b.1.cmp(&a.1));
        out
    }

    /// The best lens for EXIF lens model `model` on `camera` ([`Self::find_lenses`]'s first).
    pub fn find_lens(&self, model: &str, camera: Option<&Camera>) -> Option<&Lens> {
        self.find_lenses(model, camera).first().map(|(l, _)| *l)
    }
}
