//! Reading one lensfun database file (the format of lensfun's manual, "Database file format",
//! with the element rules of `libs/lensfun/database.cpp` in lensfun 0.3.4): `<lensdatabase
//! version="0|1">` holding `<mount>`, `<camera>` and `<lens>` entries. Parsed with roxmltree;
//! every error names the file, the line and column, and what was expected.

use std::path::Path;

use super::{Camera, DistortionCalibration, Lens, LensError, LensType, Mount, VignettingCalibration};
use crate::geometry::RadialModel;

/// The newest database format this reader knows (lensfun 0.3's `LF_MAX_DATABASE_VERSION`).
pub const MAX_DATABASE_VERSION: i64 = 1;

/// The entries of one file.
#[derive(Debug, Default)]
pub(super) struct FileEntries {
    pub mounts: Vec<Mount>,
    pub cameras: Vec<Camera>,
    pub lenses: Vec<Lens>,
}

struct Ctx<'a> {
    file: &'a Path,
    doc: &'a roxmltree::Document<'a>,
}

impl Ctx<'_> {
    fn err(&self, node: roxmltree::Node, message: impl Into<String>) -> LensError {
        let pos = self.doc.text_pos_at(node.range().start);
        LensError::Xml { file: self.file.to_path_buf(), line: pos.row, column: pos.col, message: message.into() }
    }

    fn no_attributes(&self, node: roxmltree::Node) -> Result<(), LensError> {
        if let Some(a) = node.attributes().next() {
            return Err(self.err(node, format!("<{}> takes no attributes, found `{}`", node.tag_name().name(), a.name())));
        }
        Ok(())
    }

    fn number(&self, node: roxmltree::Node, what: &str, text: &str) -> Result<f64, LensError> {
        let t = text.trim();
        t.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.err(node, format!("{what}: expected a number, found `{t}`")))
    }

    fn text(&self, node: roxmltree::Node) -> String {
        node.text().map(|t| t.trim().to_string()).unwrap_or_default()
    }
}

fn elements<'a, 'i>(node: roxmltree::Node<'a, 'i>) -> impl Iterator<Item = roxmltree::Node<'a, 'i>> {
    node.children().filter(|c| c.is_element())
}

/// Adds a multi-language string: the value without `lang` identifies the object (lensfun's
/// `lf_mlstr_add`), the translations are kept for fuzzy matching and display.
fn ml_string(ctx: &Ctx, node: roxmltree::Node, names: &mut Vec<String>, translations: &mut Vec<(String, String)>) -> Result<(), LensError> {
    let mut lang = None;
    for a in node.attributes() {
        if a.name() == "lang" {
            lang = Some(a.value().to_string());
        } else {
            return Err(ctx.err(node, format!("<{}>: unknown attribute `{}` (expected `lang`)", node.tag_name().name(), a.name())));
        }
    }
    let text = ctx.text(node);
    match lang {
        None => {
            if names.is_empty() {
                names.push(text);
            } else {
                names[0] = text;
            }
        }
        Some(l) => translations.push((l, text)),
    }
    Ok(())
}

/// Parses one database file's text.
pub(super) fn parse_file(file: &Path, text: &str) -> Result<FileEntries, LensError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let pos = e.pos();
        LensError::Xml { file: file.to_path_buf(), line: pos.row, column: pos.col, message: e.to_string() }
    })?;
    let ctx = Ctx { file, doc: &doc };
    let root = doc.root_element();
    if root.tag_name().name() != "lensdatabase" {
        return Err(ctx.err(root, format!("expected the root element <lensdatabase>, found <{}>", root.tag_name().name())));
    }
    for a in root.attributes() {
        if a.name() != "version" {
            return Err(ctx.err(root, format!("<lensdatabase>: unknown attribute `{}`", a.name())));
        }
        let v: i64 = a.value().trim().parse().map_err(|_| ctx.err(root, format!("<lensdatabase version>: expected an integer, found `{}`", a.value())))?;
        if !(0..=MAX_DATABASE_VERSION).contains(&v) {
            return Err(ctx.err(root, format!("database version {v}: this reader knows versions 0 to {MAX_DATABASE_VERSION} (lensfun's version_1 folder)")));
        }
    }
    let mut out = FileEntries::default();
    for node in elements(root) {
        match node.tag_name().name() {
            "mount" => out.mounts.push(parse_mount(&ctx, node)?),
            "camera" => out.cameras.push(parse_camera(&ctx, node)?),
            "lens" => out.lenses.push(parse_lens(&ctx, node)?),
            other => return Err(ctx.err(node, format!("unknown element <{other}> (expected <mount>, <camera> or <lens>)"))),
        }
    }
    Ok(out)
}

fn parse_mount(ctx: &Ctx, node: roxmltree::Node) -> Result<Mount, LensError> {
    ctx.no_attributes(node)?;
    let mut names = Vec::new();
    let mut translations = Vec::new();
    let mut compat = Vec::new();
    for c in elements(node) {
        match c.tag_name().name() {
            "name" => ml_string(ctx, c, &mut names, &mut translations)?,
            "compat" => {
                ctx.no_attributes(c)?;
                compat.push(ctx.text(c));
            }
            other => return Err(ctx.err(c, format!("<mount>: unknown element <{other}> (expected <name> or <compat>)"))),
        }
    }
    let name = names.into_iter().next().filter(|n| !n.is_empty()).ok_or_else(|| ctx.err(node, "invalid mount definition: no <name>"))?;
    Ok(Mount { name, compat })
}

fn parse_camera(ctx: &Ctx, node: roxmltree::Node) -> Result<Camera, LensError> {
    ctx.no_attributes(node)?;
    let (mut makers, mut maker_tr, mut models, mut model_tr, mut variants, mut variant_tr) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut mount = None;
    let mut crop = 0.0;
    for c in elements(node) {
        match c.tag_name().name() {
            "maker" => ml_string(ctx, c, &mut makers, &mut maker_tr)?,
            "model" => ml_string(ctx, c, &mut models, &mut model_tr)?,
            "variant" => ml_string(ctx, c, &mut variants, &mut variant_tr)?,
            "mount" => {
                ctx.no_attributes(c)?;
                mount = Some(ctx.text(c));
            }
            "cropfactor" => {
                ctx.no_attributes(c)?;
                crop = ctx.number(c, "<cropfactor>", &ctx.text(c))?;
            }
            other => return Err(ctx.err(c, format!("<camera>: unknown element <{other}>"))),
        }
    }
    let maker = makers.into_iter().next().unwrap_or_default();
    let model = models.into_iter().next().unwrap_or_default();
    let mount = mount.unwrap_or_default();
    if maker.is_empty() || model.is_empty() || mount.is_empty() || !(crop > 0.0) {
        return Err(ctx.err(
            node,
            format!("invalid camera definition ({maker}/{model}): a camera needs <maker>, <model>, <mount> and a positive <cropfactor>"),
        ));
    }
    Ok(Camera {
        maker,
        maker_translations: maker_tr.into_iter().map(|(_, t)| t).collect(),
        model,
        model_translations: model_tr.into_iter().map(|(_, t)| t).collect(),
        variant: variants.into_iter().next(),
        mount,
        crop_factor: crop,
    })
}

fn attr_number(ctx: &Ctx, node: roxmltree::Node, name: &str, value: &str) -> Result<f64, LensError> {
    ctx.number(node, &format!("<{} {name}>", node.tag_name().name()), value)
}

fn parse_lens(ctx: &Ctx, node: roxmltree::Node) -> Result<Lens, LensError> {
    ctx.no_attributes(node)?;
    let (mut makers, mut maker_tr, mut models, mut model_tr) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut lens = Lens {
        maker: String::new(),
        model: String::new(),
        model_translations: Vec::new(),
        mounts: Vec::new(),
        crop_factor: 0.0,
        aspect_ratio: 1.5,
        centre: (0.0, 0.0),
        lens_type: LensType::Rectilinear,
        min_focal_mm: 0.0,
        max_focal_mm: 0.0,
        min_aperture: 0.0,
        max_aperture: 0.0,
        distortion: Vec::new(),
        vignetting: Vec::new(),
        other_calibration_focals: Vec::new(),
    };
    for c in elements(node) {
        let name = c.tag_name().name();
        match name {
            "maker" => ml_string(ctx, c, &mut makers, &mut maker_tr)?,
            "model" => ml_string(ctx, c, &mut models, &mut model_tr)?,
            "mount" => {
                ctx.no_attributes(c)?;
                lens.mounts.push(ctx.text(c));
            }
            "cropfactor" => {
                ctx.no_attributes(c)?;
                lens.crop_factor = ctx.number(c, "<cropfactor>", &ctx.text(c))?;
            }
            "aspect-ratio" => {
                ctx.no_attributes(c)?;
                let t = ctx.text(c);
                lens.aspect_ratio = match t.split_once(':') {
                    Some((a, b)) => ctx.number(c, "<aspect-ratio>", a)? / ctx.number(c, "<aspect-ratio>", b)?,
                    None => ctx.number(c, "<aspect-ratio>", &t)?,
                };
            }
            "focal" | "aperture" => {
                for a in c.attributes() {
                    let v = attr_number(ctx, c, a.name(), a.value())?;
                    let (min, max) = if name == "focal" {
                        (&mut lens.min_focal_mm, &mut lens.max_focal_mm)
                    } else {
                        (&mut lens.min_aperture, &mut lens.max_aperture)
                    };
                    match a.name() {
                        "min" => *min = v,
                        "max" => *max = v,
                        "value" => {
                            *min = v;
                            *max = v;
                        }
                        other => return Err(ctx.err(c, format!("<{name}>: unknown attribute `{other}` (expected min, max or value)"))),
                    }
                }
            }
            "center" => {
                for a in c.attributes() {
                    let v = attr_number(ctx, c, a.name(), a.value())?;
                    match a.name() {
                        "x" => lens.centre.0 = v,
                        "y" => lens.centre.1 = v,
                        other => return Err(ctx.err(c, format!("<center>: unknown attribute `{other}` (expected x or y)"))),
                    }
                }
            }
            "type" => {
                ctx.no_attributes(c)?;
                let t = ctx.text(c);
                lens.lens_type = LensType::from_name(&t).ok_or_else(|| {
                    ctx.err(c, format!("invalid lens type `{t}` (expected rectilinear, fisheye, panoramic, equirectangular, orthographic, stereographic, equisolid or fisheye_thoby)"))
                })?;
            }
            "calibration" => {
                ctx.no_attributes(c)?;
                for cal in elements(c) {
                    parse_calibration(ctx, cal, &mut lens)?;
                }
            }
            other => return Err(ctx.err(c, format!("<lens>: unknown element <{other}>"))),
        }
    }
    lens.maker = makers.into_iter().next().unwrap_or_default();
    lens.model = models.into_iter().next().unwrap_or_default();
    lens.model_translations = model_tr.into_iter().map(|(_, t)| t).collect();
    let _ = maker_tr;
    lens.guess_parameters();
    // lensfun's lfLens::Check.
    let bad = lens.model.is_empty()
        || lens.mounts.is_empty()
        || !(lens.crop_factor > 0.0)
        || lens.min_focal_mm > lens.max_focal_mm
        || (lens.max_aperture != 0.0 && lens.min_aperture > lens.max_aperture)
        || lens.aspect_ratio < 1.0;
    if bad {
        return Err(ctx.err(
            node,
            format!(
                "invalid lens definition ({}/{}): a lens needs <model>, a <mount>, a positive <cropfactor>, focal min ≤ max, aperture min ≤ max and an aspect ratio ≥ 1",
                lens.maker, lens.model
            ),
        ));
    }
    Ok(lens)
}

fn parse_calibration(ctx: &Ctx, node: roxmltree::Node, lens: &mut Lens) -> Result<(), LensError> {
    let name = node.tag_name().name();
    let mut focal = 0.0;
    match name {
        "distortion" => {
            let mut model = None;
            let mut t = [0.0f64; 3];
            for a in node.attributes() {
                match a.name() {
                    "model" => {
                        model = Some(match a.value() {
                            "none" => None,
                            "poly3" => Some(RadialModel::Poly3 { k1: 0.0 }),
                            "poly5" => Some(RadialModel::Poly5 { k1: 0.0, k2: 0.0 }),
                            "ptlens" => Some(RadialModel::PtLens { a: 0.0, b: 0.0, c: 0.0 }),
                            other => return Err(ctx.err(node, format!("<distortion model=\"{other}\">: expected none, poly3, poly5 or ptlens"))),
                        })
                    }
                    "focal" => focal = attr_number(ctx, node, "focal", a.value())?,
                    "a" | "k1" => t[0] = attr_number(ctx, node, a.name(), a.value())?,
                    "b" | "k2" => t[1] = attr_number(ctx, node, a.name(), a.value())?,
                    "c" => t[2] = attr_number(ctx, node, "c", a.value())?,
                    other => return Err(ctx.err(node, format!("<distortion>: unknown attribute `{other}`"))),
                }
            }
            let model = model.ok_or_else(|| ctx.err(node, "<distortion>: missing `model` (none, poly3, poly5 or ptlens)"))?;
            // lensfun's _lf_addobj: an entry at an existing focal length replaces it in place.
            let entry = DistortionCalibration { focal_mm: focal, model: model.map(|m| m.with_terms(t)) };
            match lens.distortion.iter_mut().find(|d| d.focal_mm == focal) {
                Some(d) => *d = entry,
                None => lens.distortion.push(entry),
            }
        }
        "vignetting" => {
            let (mut aperture, mut distance, mut k) = (0.0, 0.0, [0.0f64; 3]);
            let mut model = None;
            for a in node.attributes() {
                match a.name() {
                    "model" => {
                        model = Some(match a.value() {
                            "none" => false,
                            "pa" => true,
                            other => return Err(ctx.err(node, format!("<vignetting model=\"{other}\">: expected none or pa"))),
                        })
                    }
                    "focal" => focal = attr_number(ctx, node, "focal", a.value())?,
                    "aperture" => aperture = attr_number(ctx, node, "aperture", a.value())?,
                    "distance" => distance = attr_number(ctx, node, "distance", a.value())?,
                    "k1" => k[0] = attr_number(ctx, node, "k1", a.value())?,
                    "k2" => k[1] = attr_number(ctx, node, "k2", a.value())?,
                    "k3" => k[2] = attr_number(ctx, node, "k3", a.value())?,
                    other => return Err(ctx.err(node, format!("<vignetting>: unknown attribute `{other}`"))),
                }
            }
            let pa = model.ok_or_else(|| ctx.err(node, "<vignetting>: missing `model` (none or pa)"))?;
            let entry = VignettingCalibration { focal_mm: focal, f_number: aperture, distance_m: distance, pa: pa.then_some(k) };
            match lens.vignetting.iter_mut().find(|v| v.focal_mm == focal && v.distance_m == distance && v.f_number == aperture) {
                Some(v) => *v = entry,
                None => lens.vignetting.push(entry),
            }
        }
        // Models luxcheck does not apply; their focal lengths still count for the lens's focal
        // range (lensfun's GuessParameters).
        "tca" | "crop" | "field_of_view" | "real-focal-length" => {
            for a in node.attributes() {
                if a.name() == "focal" {
                    focal = attr_number(ctx, node, "focal", a.value())?;
                }
            }
            lens.other_calibration_focals.push(focal);
        }
        other => {
            return Err(ctx.err(
                node,
                format!("<calibration>: unknown element <{other}> (expected distortion, tca, vignetting, crop, field_of_view or real-focal-length)"),
            ))
        }
    }
    Ok(())
}
