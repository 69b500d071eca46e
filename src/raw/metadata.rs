//! What a frame's file says about itself: exposure settings (rawler's metadata first,
//! kamadak-exif as fallback), sensor layout (size, active area, CFA pattern), black and
//! white levels, white balance and colour matrix. Missing values are `None` with a warning.

use std::path::{Path, PathBuf};

use rawler::cfa::CFAColor;
use rawler::imgop::xyz::Illuminant;
use rawler::rawimage::RawPhotometricInterpretation;
use rawler::RawImage;
use serde::Serialize;

use super::decode::{map_file, open_raw, OpenRaw};
use super::exif::{exif_exposure_from_bytes, missing_exposure_warnings, ExifExposure, Rational};
use super::RawError;
use rawler::rawsource::RawSource;

/// Metadata of a raw (or LDR) frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RawMetadata {
    /// The file.
    pub file: PathBuf,
    /// Container format by content: rawler's format name ("CR2", "DNG", …) or
    /// "JPEG", "PNG", "TIFF", "OpenEXR", "Radiance HDR".
    pub format: String,
    /// Exposure settings and camera identity (make, model, lens, f-number, exposure time,
    /// ISO and its Exif 2.32 speed fields, focal length and focal-plane resolution, capture
    /// time, orientation), from rawler's metadata, the EXIF tags or CIFF records (see
    /// `sources`); its fields appear at the top level of the JSON. Its own `warnings` stay
    /// empty: every warning is in [`RawMetadata::warnings`].
    #[serde(flatten)]
    pub exif: ExifExposure,
    /// Width in pixels of the active area (raw) or image (LDR).
    pub width: Option<usize>,
    /// Height in pixels of the active area (raw) or image (LDR).
    pub height: Option<usize>,
    /// Active area within the full sensor readout: [left, top, width, height].
    pub active_area: Option<[usize; 4]>,
    /// Black level of each site of the 2×2 CFA block at the active area's origin, reading order.
    pub black_level: Option<[f64; 4]>,
    /// White level (saturation) in raw units.
    pub white_level: Option<u32>,
    /// True when the white level is not in the file but guessed from the bit depth.
    pub white_level_guessed: bool,
    /// Where the white level came from: "file", "camera table" (rawler's database) or "bit depth".
    pub white_level_source: Option<String>,
    /// CFA pattern of the 2×2 block at the active area's origin ("RGGB", …), or rawler's
    /// pattern string for non-Bayer sensors.
    pub cfa_pattern: Option<String>,
    /// White-balance multipliers (R, G, B) normalised to G = 1 (DNG: 1/AsShotNeutral).
    pub wb_multipliers: Option<[f64; 3]>,
    /// XYZ → camera colour matrix (DNG ColorMatrix or rawler's camera table), row-major.
    pub colour_matrix: Option<[[f64; 3]; 3]>,
    /// The illuminant the colour matrix is calibrated for ("D65", …).
    pub colour_matrix_illuminant: Option<String>,
    /// Where each exposure value came from (`f_number`, `exposure_time`, `iso`,
    /// `focal_length_mm` → "rawler (EXIF)", "EXIF", "Nikon maker note 0x0002",
    /// "CIFF ShotInfo 0x102A", …); absent keys were not found.
    pub sources: std::collections::BTreeMap<String, String>,
    /// Whether the pixel data could be decoded.
    pub pixels_decodable: bool,
    /// Missing or inconsistent values, in words.
    pub warnings: Vec<String>,
}

impl RawMetadata {
    fn empty(path: &Path, format: String) -> Self {
        Self {
            file: path.to_path_buf(),
            format,
            exif: ExifExposure::default(),
            width: None,
            height: None,
            active_area: None,
            black_level: None,
            white_level: None,
            white_level_guessed: false,
            white_level_source: None,
            cfa_pattern: None,
            wb_multipliers: None,
            colour_matrix: None,
            colour_matrix_illuminant: None,
            sources: Default::default(),
            pixels_decodable: false,
            warnings: Vec::new(),
        }
    }
}

/// Reads of the exposure fields go through to [`RawMetadata::exif`] (`md.exif.f_number` is
/// `md.exif.f_number`), as they did when the fields were copied into this struct.
impl std::ops::Deref for RawMetadata {
    type Target = ExifExposure;
    fn deref(&self) -> &ExifExposure {
        &self.exif
    }
}

/// Reads a frame's metadata: rawler's metadata first (EXIF and maker notes, any raw format
/// rawler knows), kamadak-exif for whatever rawler lacks (and for JPEG/PNG/TIFF frames).
/// The pixel data is decoded once to tell whether it is usable; when it is not, the
/// metadata is still returned with a warning saying why.
///
/// Errors (naming the file): missing, a directory, empty, a format neither rawler nor
/// the image readers know, or content that contradicts a raw file name (a JPEG named `.CR2`).
pub fn read_metadata(path: &Path) -> Result<RawMetadata, RawError> {
    Ok(load(path)?.0)
}

/// What the content of a file is as an image container ([`crate::image::sniff_bytes`]; a DNG
/// or CR2 is a TIFF container), named as [`RawMetadata::format`] names it.
fn sniff(bytes: &[u8]) -> Option<&'static str> {
    use crate::image::ImageFormat;
    Some(match crate::image::sniff_bytes(bytes)?.image_format()? {
        ImageFormat::Jpeg => "JPEG",
        ImageFormat::Png => "PNG",
        ImageFormat::Tiff => "TIFF",
        ImageFormat::OpenExr => "OpenEXR",
        ImageFormat::Radiance => "Radiance HDR",
    })
}

fn has_raw_extension(path: &Path) -> Option<String> {
    let ext = path.extension()?.to_str()?.to_uppercase();
    let is_raw = rawler::decoders::supported_extensions().contains(&ext.as_str());
    (is_raw && !matches!(ext.as_str(), "TIF" | "TIFF")).then_some(ext)
}

/// Reads metadata and, when decodable, the raw image (rawler) of `path`.
pub(crate) fn load(path: &Path) -> Result<(RawMetadata, Option<RawImage>), RawError> {
    let source = map_file(path)?;
    let bytes = source.buf();
    let content = sniff(bytes);
    if let (Some(kind @ ("JPEG" | "PNG" | "OpenEXR" | "Radiance HDR")), Some(ext)) = (content, has_raw_extension(path))
    {
        return Err(RawError::UnsupportedFormat {
            path: path.to_path_buf(),
            reason: format!("the name says a .{ext} raw file but the content is a {kind} image; rename it if it is an LDR/HDR frame"),
        });
    }
    match open_raw(path, &source) {
        Ok(raw) => Ok(load_raw(path, &source, &raw)),
        // A TIFF-like file that rawler cannot open but whose name says raw is a damaged raw,
        // not a TIFF image.
        Err(RawError::UnsupportedFormat { reason, .. }) if has_raw_extension(path).is_some() => Err(RawError::Decode {
            path: path.to_path_buf(),
            message: format!(
                "not a readable {} raw file: rawler has no decoder for its content (a damaged file, or a headerless raw such as the Kodak C330's that only LibRaw recognises, by its file size), so neither its pixels nor any metadata can be read ({reason})",
                has_raw_extension(path).unwrap_or_default()
            ),
        }),
        Err(RawError::UnsupportedFormat { .. }) if content.is_some() => {
            Ok((load_image_file(path, bytes, content.unwrap_or_default()), None))
        }
        Err(RawError::UnsupportedFormat { reason, .. }) => Err(RawError::UnsupportedFormat {
            path: path.to_path_buf(),
            reason: format!(
                "not a raw format rawler knows, nor JPEG/PNG/TIFF/OpenEXR/Radiance ({reason}); first bytes {:02X?}",
                &bytes[..bytes.len().min(8)]
            ),
        }),
        Err(e) => Err(e),
    }
}

/// Metadata of a non-raw image (JPEG, PNG, TIFF, OpenEXR, Radiance): EXIF if any, its size.
fn load_image_file(path: &Path, bytes: &[u8], kind: &str) -> RawMetadata {
    let mut md = RawMetadata::empty(path, kind.to_string());
    match kind {
        "JPEG" | "PNG" | "TIFF" => match exif_exposure_from_bytes(path, bytes) {
            Ok(exif) => {
                apply_exif(&mut md, &exif, true);
                note_sources(&mut md, "EXIF", exif.iso_source.as_deref());
            }
            Err(e) => {
                md.warnings.push(strip_path(&e.to_string(), path));
                md.warnings.extend(missing_exposure_warnings(false, false, false, false, "the file"));
            }
        },
        _ => md.warnings.push(format!(
            "{kind} files carry no EXIF exposure settings; give f_number, exposure_time, iso and focal_length_mm in the manifest"
        )),
    }
    let dims = match kind {
        "OpenEXR" => exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
            .ok()
            .and_then(|m| m.headers.first().map(|h| (h.layer_size.width(), h.layer_size.height()))),
        _ => image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .ok()
            .and_then(|r| r.into_dimensions().ok())
            .map(|(w, h)| (w as usize, h as usize)),
    };
    if let Some((w, h)) = dims {
        md.width = Some(w);
        md.height = Some(h);
    }
    md.warnings
        .push(format!("{kind} is not a raw format: no CFA, black or white level"));
    md
}

/// Lossy-JPEG LinearRaw DNGs (compression 34892, 8-bit tiles): rawler returns the 8-bit
/// codes with white level 255, but the codes are an encoding. DNG 1.4 §6 (OpcodeList2,
/// tag 51009) stores its inverse as a MapPolynomial opcode (id 8) per plane: value =
/// Σ cⱼ (code/255)ʲ on [0, 1]. The samples are mapped through it here as LibRaw does
/// (`lossy_dng_load_raw`: 256-entry table per plane, `value · 65535` truncated), white
/// level 65535; a file with a LinearizationTable (50712) is mapped through that instead.
/// Without either, the codes are left as they are, with a warning.
fn linearise_lossy_linear_raw(img: &mut RawImage, raw: &OpenRaw, path: &Path, warnings: &mut Vec<String>) {
    let white = img.whitelevel.0.first().copied().unwrap_or(0);
    if white > 255 {
        return; // not 8-bit codes: already linear (rawler applies LinearizationTable itself)
    }
    let mut tables: Vec<Option<Vec<u16>>> = vec![None, None, None];
    let mut what = String::new();
    if let Some(table) = raw.raw_ifd_u16s(path, 50712, 65536).filter(|t| !t.is_empty()) {
        let last = table.len() - 1;
        let t: Vec<u16> = (0..256).map(|i| table[i.min(last)]).collect();
        tables = vec![Some(t.clone()), Some(t.clone()), Some(t)];
        what = format!("LinearizationTable ({} entries)", table.len());
    } else if let Some(ops) = raw.raw_ifd_bytes(path, 51009) {
        for (plane, planes, coeffs) in map_polynomials(&ops) {
            let t: Vec<u16> = (0..256)
                .map(|i| {
                    let x = i as f64 / 255.0;
                    let v: f64 = coeffs.iter().enumerate().map(|(j, c)| c * x.powi(j as i32)).sum();
                    (v * 65535.0).clamp(0.0, 65535.0) as u16
                })
                .collect();
            for p in plane..(plane + planes.max(1)).min(3) {
                tables[p] = Some(t.clone());
            }
        }
        what = "OpcodeList2 MapPolynomial".into();
    }
    if tables.iter().any(Option::is_none) {
        warnings.push(format!("{white}-level LinearRaw samples without a LinearizationTable or MapPolynomial for every plane: used as decoded"));
        return;
    }
    let rawler::RawImageData::Integer(data) = &mut img.data else { return };
    let tables: Vec<Vec<u16>> = tables.into_iter().flatten().collect();
    for px in data.chunks_exact_mut(3) {
        for (c, v) in px.iter_mut().enumerate() {
            *v = tables[c][(*v as usize).min(255)];
        }
    }
    img.whitelevel = rawler::rawimage::WhiteLevel(vec![65535; img.whitelevel.0.len().max(1)]);
    warnings.push(format!("lossy-JPEG LinearRaw: 8-bit codes mapped through the {what} (as LibRaw does), white level 65535"));
}

/// MapPolynomial opcodes (id 8) of a DNG opcode list (big-endian, DNG 1.4 §6.2): (plane,
/// planes, coefficients).
fn map_polynomials(ops: &[u8]) -> Vec<(usize, usize, Vec<f64>)> {
    let u32_at = |i: usize| ops.get(i..i + 4).map(|b| u32::from_be_bytes([b[0], b[1], b[2], b[3]]));
    let f64_at = |i: usize| ops.get(i..i + 8).map(|b| f64::from_be_bytes(b.try_into().expect("8 bytes")));
    let mut out = Vec::new();
    let Some(count) = u32_at(0) else { return out };
    let mut pos = 4;
    for _ in 0..count.min(64) {
        let (Some(id), Some(size)) = (u32_at(pos), u32_at(pos + 12)) else { break };
        let body = pos + 16;
        if id == 8 {
            // Top, Left, Bottom, Right, Plane, Planes, RowPitch, ColPitch, Degree, coefficients.
            if let (Some(plane), Some(planes), Some(degree)) = (u32_at(body + 16), u32_at(body + 20), u32_at(body + 32)) {
                let coeffs: Option<Vec<f64>> = (0..=degree.min(8) as usize).map(|j| f64_at(body + 36 + 8 * j)).collect();
                if let Some(c) = coeffs {
                    out.push((plane as usize, planes as usize, c));
                }
            }
        }
        pos = body + size as usize;
    }
    out
}

/// Records `source` for every exposure value present in `md` that has no source yet.
fn note_sources(md: &mut RawMetadata, source: &str, iso_source: Option<&str>) {
    let present = [
        ("f_number", md.exif.f_number.is_some()),
        ("exposure_time", md.exif.exposure_time.is_some()),
        ("iso", md.exif.iso.is_some()),
        ("focal_length_mm", md.exif.focal_length_mm.is_some()),
    ];
    for (key, is_some) in present {
        if is_some && !md.sources.contains_key(key) {
            let s = if key == "iso" { iso_source.unwrap_or(source) } else { source };
            md.sources.insert(key.to_string(), s.to_string());
        }
    }
}

/// Fills exposure values a CIFF (Canon CRW) file keeps in its ShotInfo and FocalLength
/// records ([`super::makernote::ciff_exposure`]) where nothing else had them.
fn apply_ciff(md: &mut RawMetadata, bytes: &[u8]) {
    let Some(c) = super::makernote::ciff_exposure(bytes) else { return };
    let mut put = |key: &str, source: &str| {
        md.sources.entry(key.to_string()).or_insert_with(|| source.to_string());
    };
    if md.exif.f_number.is_none() {
        if let Some(v) = c.f_number {
            md.exif.f_number = Some(Rational::approximate(v));
            put("f_number", "CIFF ShotInfo 0x102A (Canon Av code, 2^(Av/2))");
        }
    }
    if md.exif.exposure_time.is_none() {
        if let Some(v) = c.exposure_time {
            md.exif.exposure_time = Some(Rational::approximate(v));
            put("exposure_time", "CIFF ShotInfo 0x102A (Canon Tv code, 2^-Tv s)");
        }
    }
    if md.exif.iso.is_none() {
        if let Some(v) = c.iso {
            md.exif.iso = Some(v);
            put("iso", "CIFF ShotInfo 0x102A (BaseISO x AutoISO / 100)");
        }
    }
    if md.exif.focal_length_mm.is_none() {
        if let Some(v) = c.focal_length_mm {
            md.exif.focal_length_mm = Some(Rational::approximate(v));
            put("focal_length_mm", "CIFF FocalLength 0x1029");
        }
    }
}

fn strip_path(message: &str, path: &Path) -> String {
    let prefix = format!("{}: ", path.display());
    message.strip_prefix(&prefix).unwrap_or(message).to_string()
}

/// Copies EXIF fields into `md` where `md` has none (`all`: also warn about missing exposure).
fn apply_exif(md: &mut RawMetadata, exif: &ExifExposure, all: bool) {
    macro_rules! fill {
        ($($f:ident),*) => { $( if md.exif.$f.is_none() { md.exif.$f = exif.$f.clone(); } )* };
    }
    fill!(
        make,
        model,
        lens,
        f_number,
        exposure_time,
        iso,
        sensitivity_type,
        recommended_exposure_index,
        iso_speed,
        iso_speed_latitude_yyy,
        iso_speed_latitude_zzz,
        focal_length_mm,
        focal_length_35mm,
        focal_plane_x_resolution,
        focal_plane_y_resolution,
        focal_plane_resolution_unit,
        capture_time,
        orientation
    );
    if all {
        md.warnings.extend(exif.warnings.iter().cloned());
    }
}

fn rational(r: &rawler::formats::tiff::Rational) -> Option<Rational> {
    (r.d != 0).then(|| Rational::new(r.n as i64, r.d as i64))
}

fn load_raw(path: &Path, source: &RawSource, raw: &OpenRaw) -> (RawMetadata, Option<RawImage>) {
    let bytes = source.buf();
    let mut md = RawMetadata::empty(path, raw.format());
    // 1. rawler's metadata (EXIF + maker notes).
    match raw.metadata(path, source) {
        Ok(m) => {
            let e = &m.exif;
            md.exif.f_number = e.fnumber.as_ref().and_then(rational);
            md.exif.exposure_time = e.exposure_time.as_ref().and_then(rational);
            md.exif.iso = e.iso_speed_ratings.map(u32::from).filter(|&v| v > 0);
            md.exif.sensitivity_type = e.sensitivity_type;
            md.exif.recommended_exposure_index = e.recommended_exposure_index;
            md.exif.iso_speed = e.iso_speed;
            md.exif.focal_length_mm = e.focal_length.as_ref().and_then(rational);
            md.exif.capture_time = e.date_time_original.clone();
            md.exif.orientation = e.orientation;
            md.exif.lens = e
                .lens_model
                .clone()
                .or_else(|| m.lens.as_ref().map(|l| format!("{} {}", l.lens_make, l.lens_model)));
            if !m.make.is_empty() {
                md.exif.make = Some(m.make.clone());
            }
            if !m.model.is_empty() {
                md.exif.model = Some(m.model.clone());
            }
        }
        Err(e) => md.warnings.push(format!(
            "rawler could not read the metadata: {}",
            strip_path(&e.to_string(), path)
        )),
    }
    note_sources(&mut md, "rawler (EXIF)", None);
    // 2. kamadak-exif: the file's own strings for make/model, and anything rawler lacked.
    let exif = exif_exposure_from_bytes(path, bytes).ok();
    if let Some(exif) = &exif {
        for (name, ours, theirs) in [
            ("f_number", md.exif.f_number, exif.f_number),
            ("exposure_time", md.exif.exposure_time, exif.exposure_time),
            ("focal_length_mm", md.exif.focal_length_mm, exif.focal_length_mm),
        ] {
            if let (Some(a), Some(b)) = (ours, theirs) {
                if a.value() != b.value() {
                    md.warnings.push(format!(
                        "{name}: rawler reads {a}, the EXIF tag holds {b}; using rawler's"
                    ));
                }
            }
        }
        if exif.make.is_some() {
            md.exif.make = exif.make.clone();
        }
        if exif.model.is_some() {
            md.exif.model = exif.model.clone();
        }
        apply_exif(&mut md, exif, false);
        note_sources(&mut md, "EXIF", exif.iso_source.as_deref());
    }
    // CIFF (Canon CRW) has no Exif IFD: its records hold the exposure.
    apply_ciff(&mut md, bytes);
    // Exif 2.3 §4.6.5: PhotographicSensitivity is a SHORT, so ISO above 65535 is stored as
    // 65535 with the real value in RecommendedExposureIndex or ISOSpeed.
    let fuller = md.exif.recommended_exposure_index.or(md.exif.iso_speed);
    if md.exif.iso.is_none() || (md.exif.iso == Some(65535) && fuller.is_some_and(|v| v > 65535)) {
        md.exif.iso = fuller.or(md.exif.iso);
        if fuller.is_some() {
            let s = if md.exif.recommended_exposure_index.is_some() { "EXIF RecommendedExposureIndex 0x8832" } else { "EXIF ISOSpeed 0x8833" };
            md.sources.insert("iso".into(), s.into());
        }
    }
    md.warnings.extend(missing_exposure_warnings(
        md.exif.f_number.is_some(),
        md.exif.exposure_time.is_some(),
        md.exif.iso.is_some(),
        md.exif.focal_length_mm.is_some(),
        "the file's metadata",
    ));
    // 3. The raw image: layout, levels, colour.
    let image = match raw.image(path, source, false) {
        Ok(mut img) => {
            md.pixels_decodable = true;
            if img.cpp == 3 {
                linearise_lossy_linear_raw(&mut img, raw, path, &mut md.warnings);
            }
            Some(img)
        }
        Err(e) => {
            md.warnings.push(format!(
                "pixels could not be decoded: {}",
                strip_path(&e.to_string(), path)
            ));
            None
        }
    };
    // Without pixels, rawler's dummy decode may still give the layout and levels.
    let dummy;
    let layout = match &image {
        Some(img) => Some(img),
        None => {
            dummy = raw.image(path, source, true).ok();
            dummy.as_ref()
        }
    };
    if let Some(img) = layout {
        fill_layout(&mut md, img, raw, path);
    }
    (md, image)
}

/// The active area [left, top, width, height] of a raw image (the whole readout if none),
/// trimmed to LibRaw's visible area where rawler's sensor area still holds masked rows
/// ([`LIBRAW_VISIBLE_TRIM`]).
pub(crate) fn active_area(img: &RawImage) -> [usize; 4] {
    let [left, top, mut width, mut height] = match img.active_area {
        Some(r) => [r.p.x, r.p.y, r.d.w, r.d.h],
        None => [0, 0, img.width, img.height],
    };
    let camera = (img.camera.clean_make.as_str(), img.camera.clean_model.as_str());
    if let Some(&(_, _, bottom, right)) = LIBRAW_VISIBLE_TRIM.iter().find(|(make, model, _, _)| (*make, *model) == camera) {
        // Trims are even, so the CFA phase at the origin is unchanged.
        height = height.saturating_sub(bottom);
        width = width.saturating_sub(right);
    }
    [left, top, width, height]
}

/// Cameras whose rawler sensor area (`active_area` of its camera table) includes masked
/// border rows/columns that LibRaw excludes: (make, model, bottom rows, right columns) to
/// drop. Canon EOS D30: LibRaw's (dcraw's) size table gives the 2224 × 1456 readout margins
/// left 48, top 6, bottom 2 (visible 2176 × 1448); rawler's table has only left 48, top 6, so
/// its last two rows are optical-black pixels (≈ the black level) inside the image.
const LIBRAW_VISIBLE_TRIM: &[(&str, &str, usize, usize)] = &[("Canon", "EOS D30", 2, 0)];

pub(crate) fn bayer_sites(img: &RawImage) -> Option<[u8; 4]> {
    let RawPhotometricInterpretation::Cfa(cfg) = &img.photometric else {
        return None;
    };
    let cfa = &cfg.cfa;
    if cfa.width != 2 || cfa.height != 2 {
        return None;
    }
    let [left, top, _, _] = active_area(img);
    let mut sites = [0u8; 4];
    for (i, site) in sites.iter_mut().enumerate() {
        *site = match cfa.cfa_color_at(top + i / 2, left + i % 2) {
            CFAColor::RED => 0,
            CFAColor::GREEN => 1,
            CFAColor::BLUE => 2,
            _ => return None,
        };
    }
    Some(sites)
}

/// Black level of each site of the 2×2 block at the active-area origin (reading order).
pub(crate) fn black_levels(img: &RawImage) -> Option<[f64; 4]> {
    let b = &img.blacklevel;
    if b.cpp != 1 || b.width == 0 || b.height == 0 || b.levels.len() < b.width * b.height {
        return None;
    }
    let mut out = [0.0; 4];
    for (i, v) in out.iter_mut().enumerate() {
        let (r, c) = (i / 2, i % 2);
        let l = &b.levels[(r % b.height) * b.width + c % b.width];
        *v = l.n as f64 / l.d as f64;
    }
    Some(out)
}

fn illuminant_name(i: Illuminant) -> String {
    match i {
        Illuminant::D65 => "D65".into(),
        Illuminant::D50 => "D50".into(),
        Illuminant::A => "A".into(),
        other => format!("{other:?}"),
    }
}

fn fill_layout(md: &mut RawMetadata, img: &RawImage, raw: &OpenRaw, path: &Path) {
    let area = active_area(img);
    md.active_area = Some(area);
    md.width = Some(area[2]);
    md.height = Some(area[3]);
    let linear_raw = img.cpp == 3;
    if img.cpp != 1 && !linear_raw {
        md.warnings.push(format!(
            "{} samples per pixel: neither a CFA raw nor a LinearRaw DNG, cannot be developed",
            img.cpp
        ));
    }
    md.cfa_pattern = match bayer_sites(img) {
        Some(sites) => Some(sites.iter().map(|&s| ['R', 'G', 'B'][s as usize]).collect()),
        None => match &img.photometric {
            RawPhotometricInterpretation::Cfa(cfg) => Some(cfg.cfa.name.clone()),
            _ => None,
        },
    };
    md.black_level = black_levels(img);
    if linear_raw {
        // LinearRaw: one black per channel, reported as [R, G, B, G] in the 2×2 slots.
        md.black_level = super::linear_raw::channel_blacks(&img.blacklevel).map(|b| [b[0], b[1], b[2], b[1]]);
        md.cfa_pattern = Some("LinearRaw (3 samples per pixel)".into());
    }
    if md.black_level.is_none() {
        md.warnings
            .push("black level per CFA site could not be determined".into());
    }
    md.white_level = img.whitelevel.0.first().copied();
    let (source, guessed) = if md.format == "DNG" {
        match raw.raw_ifd_has_tag(path, 50717) {
            Some(false) => ("bit depth", true),
            _ => ("file", false),
        }
    } else if img.camera.whitelevel.is_some() {
        ("camera table", false)
    } else {
        ("file", false)
    };
    md.white_level_source = Some(source.into());
    md.white_level_guessed = guessed;
    if guessed {
        md.warnings.push(format!(
            "white level {} is guessed from the bit depth (no WhiteLevel tag)",
            md.white_level.unwrap_or(0)
        ));
    }
    let wb = img.wb_coeffs;
    md.wb_multipliers = (wb[..3].iter().all(|v| v.is_finite() && *v > 0.0))
        .then(|| [wb[0] as f64 / wb[1] as f64, 1.0, wb[2] as f64 / wb[1] as f64]);
    if md.wb_multipliers.is_none() {
        md.warnings.push("no white-balance multipliers in the file".into());
    }
    let matrix = img
        .color_matrix_find_first([Illuminant::D65, Illuminant::D50, Illuminant::A])
        .or_else(|| img.color_matrix.iter().next().map(|(i, m)| (*i, m.clone())));
    match matrix {
        Some((ill, m)) if m.len() == 9 => {
            let mut cm = [[0.0; 3]; 3];
            for (k, v) in m.iter().enumerate() {
                cm[k / 3][k % 3] = *v as f64;
            }
            md.colour_matrix = Some(cm);
            md.colour_matrix_illuminant = Some(illuminant_name(ill));
        }
        Some((_, m)) => md
            .warnings
            .push(format!("colour matrix has {} entries (not a 3-colour sensor)", m.len())),
        None => md
            .warnings
            .push("no colour matrix in the file or rawler's camera table".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sniff_knows_the_image_formats() {
        assert_eq!(sniff(&[0xFF, 0xD8, 0xFF, 0xE1]), Some("JPEG"));
        assert_eq!(sniff(b"II*\0\x08\0\0\0"), Some("TIFF"));
        assert_eq!(sniff(b"#?RADIANCE\n"), Some("Radiance HDR"));
        assert_eq!(sniff(b"FUJIFILM"), None);
    }
}
