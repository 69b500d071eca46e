//! `--half` and `--compression`: how every command that writes an OpenEXR file stores it
//! (`calibrate`, `develop`, `merge`).

use crate::image::{ExrCompression, ExrSample};

/// The stored form of a written OpenEXR file.
#[derive(Debug, Clone, clap::Args)]
pub struct ExrOutput {
    /// Write 16-bit half floats instead of 32-bit floats (fails if a value exceeds 65504).
    #[arg(long)]
    pub half: bool,
    /// Compression of the written EXR, named as OpenEXR names it: none, rle, zips, zip
    /// (OpenEXR's default), piz. The lossy ones (pxr24, b44, b44a, dwaa, dwab) are refused:
    /// they would change the written values.
    #[arg(long, default_value = "zip", value_name = "NAME", value_parser = parse_compression)]
    pub compression: ExrCompression,
}

impl ExrOutput {
    /// The sample type `--half` asks for.
    pub fn sample(&self) -> ExrSample {
        if self.half {
            ExrSample::Half
        } else {
            ExrSample::Float
        }
    }
}

fn parse_compression(s: &str) -> Result<ExrCompression, String> {
    s.parse()
}
