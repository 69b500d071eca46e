//! luxcheck's side of `scripts/crosscheck_lensfun.py`: reads one JSON request on stdin,
//! evaluates it with the `luxcheck::lens` library and prints one JSON answer on stdout.
//!
//! Request (every list optional):
//! ```json
//! {"db": "/usr/share/lensfun/version_1",
//!  "cameras": [{"make": "NIKON CORPORATION", "model": "NIKON D1", "width": 2000, "height": 1312}],
//!  "lenses": [{"model": "Nikkor 18-55mm f/3.5-5.6G", "camera": {"make": "...", "model": "..."}}],
//!  "evaluations": [{"maker": "Nikon", "model": "...", "crop_factor": 1.5, "camera_crop": 1.5,
//!                   "width": 3000, "height": 2000, "focal": 24, "aperture": 4, "distance": 10,
//!                   "points": [[0.5, 0.5], [1500, 1000]]}]}
//! ```
//! Points are luxcheck pixel coordinates (pixel centres at half integers). The answer gives the
//! database's counts, each camera and lens found (or null), and for each evaluation the
//! vignetting factor and the distorted coordinates at each point (null without a profile).
//!
//! Run: `cargo run --release --example lens_eval < request.json`.

use std::io::Read;
use std::path::PathBuf;

use luxcheck::lens::{same_name, Database};
use serde_json::{json, Value};

fn num(v: &Value, key: &str) -> Result<f64, String> {
    v.get(key).and_then(Value::as_f64).ok_or_else(|| format!("request: `{key}` must be a number in {v}"))
}

fn text<'a>(v: &'a Value, key: &str) -> Result<&'a str, String> {
    v.get(key).and_then(Value::as_str).ok_or_else(|| format!("request: `{key}` must be a string in {v}"))
}

fn run() -> Result<Value, String> {
    let mut input = String::new();
    std::io::stdin().read_to_string(&mut input).map_err(|e| format!("stdin: {e}"))?;
    let req: Value = serde_json::from_str(&input).map_err(|e| format!("request is not JSON: {e}"))?;
    let explicit = req.get("db").and_then(Value::as_str).map(PathBuf::from);
    let db = Database::open(explicit.as_deref()).map_err(|e| e.to_string())?;
    let empty = Vec::new();
    let list = |k: &str| req.get(k).and_then(Value::as_array).unwrap_or(&empty).clone();

    let mut cameras = Vec::new();
    for q in list("cameras") {
        let cam = db.find_camera(text(&q, "make")?, text(&q, "model")?);
        cameras.push(match cam {
            None => Value::Null,
            Some(c) => {
                let sensor = match (q.get("width").and_then(Value::as_u64), q.get("height").and_then(Value::as_u64)) {
                    (Some(w), Some(h)) => {
                        let s = c.sensor_size(w as usize, h as usize);
                        json!({"width_mm": s.width_mm, "height_mm": s.height_mm, "source": s.source})
                    }
                    _ => Value::Null,
                };
                json!({"maker": c.maker, "model": c.model, "crop_factor": c.crop_factor, "mount": c.mount, "sensor": sensor})
            }
        });
    }

    let mut lenses = Vec::new();
    for q in list("lenses") {
        let camera = match q.get("camera") {
            Some(c) if c.is_object() => db.find_camera(text(c, "make")?, text(c, "model")?),
            _ => None,
        };
        let found = db.find_lenses(text(&q, "model")?, camera);
        lenses.push(match found.first() {
            None => Value::Null,
            Some((l, score)) => {
                let tied = found.iter().filter(|(_, s)| s == score).count();
                json!({"maker": l.maker, "model": l.model, "crop_factor": l.crop_factor, "score": score, "tied": tied})
            }
        });
    }

    let mut evaluations = Vec::new();
    for q in list("evaluations") {
        let (maker, model, crop) = (text(&q, "maker")?, text(&q, "model")?, num(&q, "crop_factor")?);
        let lens = db
            .lenses()
            .iter()
            .find(|l| same_name(&l.maker, maker) && same_name(&l.model, model) && (l.crop_factor - crop).abs() < 1e-4)
            .ok_or_else(|| format!("no lens {maker} / {model} (crop {crop}) in the database"))?;
        let (w, h) = (num(&q, "width")? as usize, num(&q, "height")? as usize);
        let camera_crop = num(&q, "camera_crop")?;
        let focal = num(&q, "focal")?;
        let points: Vec<(f64, f64)> = q
            .get("points")
            .and_then(Value::as_array)
            .unwrap_or(&empty)
            .iter()
            .map(|p| (p[0].as_f64().unwrap_or(f64::NAN), p[1].as_f64().unwrap_or(f64::NAN)))
            .collect();
        let vignetting = lens.vignetting_at(focal, num(&q, "aperture")?, num(&q, "distance")?);
        let distortion = lens.distortion_at(focal);
        let factors = vignetting.map(|v| points.iter().map(|&(x, y)| v.factor(x, y, w, h, camera_crop)).collect::<Vec<_>>());
        let frame = distortion.map(|d| d.on_frame(w, h, camera_crop));
        let distorted = frame.map(|f| points.iter().map(|&(x, y)| f.distort(x, y)).map(|(x, y)| [x, y]).collect::<Vec<_>>());
        let roundtrip = frame.map(|f| {
            points
                .iter()
                .map(|&(x, y)| {
                    let (xd, yd) = f.distort(x, y);
                    f.undistort(xd, yd).map_or(Value::Null, |(xu, yu)| json!([xu, yu]))
                })
                .collect::<Vec<_>>()
        });
        evaluations.push(json!({
            "vignetting": factors,
            "vignetting_terms": vignetting.map(|v| v.k.to_vec()),
            "distortion_model": distortion.map(|d| d.model.name()),
            "distortion_terms": distortion.map(|d| d.model.terms().to_vec()),
            "distorted": distorted,
            "roundtrip": roundtrip,
        }));
    }

    Ok(json!({
        "db": db.folder,
        "files": db.files.len(),
        "counts": {"cameras": db.cameras().len(), "lenses": db.lenses().len(), "mounts": db.mounts().len()},
        "cameras": cameras,
        "lenses": lenses,
        "evaluations": evaluations,
    }))
}

fn main() {
    match run() {
        Ok(v) => println!("{v}"),
        Err(e) => {
            eprintln!("lens_eval: {e}");
            std::process::exit(2);
        }
    }
}
