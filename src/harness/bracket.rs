//! A capture whose manifest names a bracket instead of an HDRI: merge it first.

use crate::compare::{Flag, FlagKind};
use crate::image::Image;
use crate::manifest::BracketSpec;
use crate::merge::{self, MergeMode, MergeOptions, Response, Weighting};

/// Merges `bracket` (frames already resolved against the manifest's folder) into the
/// capture's panorama, with the mode, weighting and response the manifest names: robust by
/// default; the sRGB decoding curve for 8/16-bit frames and linear for float frames unless
/// `response` says otherwise (`linear`, `srgb`, `gamma:G`, an hdrgen `.rsp` file, or
/// `debevec1997` to recover it from the frames). Returns the image and the merge's warnings.
/// Frames clipped in every exposure are returned as a `clipped_hdri` flag with their count.
pub fn merge_bracket(bracket: &BracketSpec) -> Result<(Image, Option<Flag>, Vec<String>), String> {
    let first = bracket.frames.first().ok_or("the bracket has no frames")?;
    let weighting = match &bracket.weighting {
        Some(name) => Weighting::from_name(name).ok_or_else(|| format!("bracket.weighting `{name}`: expected one of {}", Weighting::known_names()))?,
        None => MergeOptions::default().weighting,
    };
    let recover = bracket.response.as_deref().is_some_and(|r| r.eq_ignore_ascii_case("debevec1997"));
    let response = match &bracket.response {
        _ if recover => Response::Linear,
        Some(spec) => Response::from_spec(spec).map_err(|e| format!("bracket.response: {e}"))?,
        None if merge::is_float_image(first) => Response::Linear,
        None => Response::Srgb,
    };
    let mode = if bracket.mode == "compat" { MergeMode::Compat } else { MergeMode::Robust };
    let mut opts = MergeOptions {
        mode,
        weighting,
        response,
        f_number: bracket.f_number.clone(),
        exposure_time: bracket.exposure_time.clone(),
        iso: bracket.iso.clone(),
        ..MergeOptions::default()
    };
    let frames = merge::read_frames(&bracket.frames, &opts).map_err(|e| e.to_string())?;
    if recover {
        opts.response = Response::Table(merge::recover_response_debevec1997(&frames).map_err(|e| e.to_string())?);
    }
    let result = merge::merge_frames(&frames, &opts).map_err(|e| e.to_string())?;
    let clipped = (result.clipped_in_all_frames > 0).then(|| Flag {
        kind: FlagKind::ClippedHdri,
        evidence: format!(
            "{} pixels are clipped in every frame of the bracket; they hold {:.2} % of the merged luminance, which is a lower bound",
            result.clipped_in_all_frames,
            100.0 * result.clipped_luminance_fraction
        ),
    });
    Ok((result.image, clipped, result.warnings))
}
