//! Raw frames: rawler decode (panics contained), EXIF exposure, black/white levels, CFA,
//! demosaic, DNG writing; LDR frames (JPEG/PNG/TIFF) linearised by a curve or response.

pub mod ldr;
