//! The one format sniffer: what a file is by its content, never by its name. The first bytes
//! name the container (OpenEXR, Radiance, TIFF, PNG, JPEG, and the TIFF variants with their
//! own magic number); a TIFF container is then told apart from a camera raw stored in one by
//! its first IFD (DNG: DNGVersion, tag 50706, DNG 1.4 §4) or its header (Canon CR2: `CR` at
//! byte 8, after the TIFF header).
//!
//! Magic numbers: OpenEXR file layout §1 (`76 2f 31 01`); Radiance `#?` program line; TIFF 6.0
//! §2 (`II*\0`, `MM\0*`); PNG §5.2; JPEG (SOI `FF D8` + a marker `FF`); Panasonic RW2 `IIU\0`
//! and Olympus ORF `IIRO`/`IIRS`/`MMOR` (the magic numbers LibRaw and exiftool recognise).

use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use super::ImageFormat;

/// A file format recognised by content.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileFormat {
    /// OpenEXR.
    OpenExr,
    /// Radiance RGBE.
    Radiance,
    /// A TIFF image (a TIFF container that is not one of the raws below).
    Tiff,
    /// PNG.
    Png,
    /// JPEG.
    Jpeg,
    /// A DNG: a TIFF whose IFD0 holds DNGVersion (50706).
    Dng,
    /// A Canon CR2: a TIFF with `CR` at byte 8.
    Cr2,
    /// A Panasonic RW2 / RAW (TIFF variant, magic `IIU\0`).
    Rw2,
    /// An Olympus ORF (TIFF variant, magic `IIRO`, `IIRS` or `MMOR`).
    Orf,
}

impl FileFormat {
    /// The image container [`super::read_image`] would decode the file as: a DNG or CR2 is a
    /// TIFF container; `None` for the TIFF variants (RW2, ORF), which image readers refuse.
    pub fn image_format(self) -> Option<ImageFormat> {
        Some(match self {
            Self::OpenExr => ImageFormat::OpenExr,
            Self::Radiance => ImageFormat::Radiance,
            Self::Tiff | Self::Dng | Self::Cr2 => ImageFormat::Tiff,
            Self::Png => ImageFormat::Png,
            Self::Jpeg => ImageFormat::Jpeg,
            Self::Rw2 | Self::Orf => return None,
        })
    }

    /// Whether the file is a camera raw (developed by [`crate::raw`], not read as an image).
    pub fn is_raw(self) -> bool {
        matches!(self, Self::Dng | Self::Cr2 | Self::Rw2 | Self::Orf)
    }

    /// Whether the container is TIFF with a non-standard magic number (RW2, ORF), which a
    /// TIFF parser reads once the magic is replaced by 42.
    pub fn is_tiff_variant(self) -> bool {
        matches!(self, Self::Rw2 | Self::Orf)
    }
}

/// Bytes read from the start of a file to recognise it.
const HEAD: usize = 16;
/// Largest IFD0 entry count examined (a real IFD0 has a few dozen).
const MAX_IFD_ENTRIES: u64 = 4096;

/// The format of the file at `path` (`Ok(None)`: none luxcheck knows, or a directory).
/// Reads the first bytes and, for a TIFF, IFD0's entries. I/O errors are returned as such.
pub fn sniff_file(path: &Path) -> std::io::Result<Option<FileFormat>> {
    let mut file = std::fs::File::open(path)?;
    if file.metadata()?.is_dir() {
        return Ok(None);
    }
    sniff_reader(&mut file)
}

/// The format of a file whose bytes (all, or a prefix holding IFD0) are `bytes`.
///
/// ```
/// use luxcheck::image::sniff::{sniff_bytes, FileFormat};
/// assert_eq!(sniff_bytes(&[0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0]), Some(FileFormat::OpenExr));
/// assert_eq!(sniff_bytes(b"IIU\0\x08\0\0\0"), Some(FileFormat::Rw2));
/// assert_eq!(sniff_bytes(b"GIF89a"), None);
/// ```
pub fn sniff_bytes(bytes: &[u8]) -> Option<FileFormat> {
    sniff_reader(&mut std::io::Cursor::new(bytes)).ok().flatten()
}

fn sniff_reader<R: Read + Seek>(r: &mut R) -> std::io::Result<Option<FileFormat>> {
    let mut head = [0u8; HEAD];
    let n = read_up_to(r, &mut head)?;
    let head = &head[..n];
    match head.get(..4) {
        Some(b"IIU\0") => return Ok(Some(FileFormat::Rw2)),
        Some(b"IIRO" | b"IIRS" | b"MMOR") => return Ok(Some(FileFormat::Orf)),
        _ => {}
    }
    Ok(Some(match ImageFormat::from_magic(head) {
        None => return Ok(None),
        Some(ImageFormat::OpenExr) => FileFormat::OpenExr,
        Some(ImageFormat::Radiance) => FileFormat::Radiance,
        Some(ImageFormat::Png) => FileFormat::Png,
        Some(ImageFormat::Jpeg) => FileFormat::Jpeg,
        Some(ImageFormat::Tiff) if head.get(8..10) == Some(b"CR") => FileFormat::Cr2,
        Some(ImageFormat::Tiff) if ifd0_has_tag(r, head, 50706).unwrap_or(false) => FileFormat::Dng,
        Some(ImageFormat::Tiff) => FileFormat::Tiff,
    }))
}

/// Whether IFD0 of the TIFF starting with `head` holds an entry with `tag` (TIFF 6.0 §2:
/// the IFD0 offset at byte 4; 2-byte entry count; 12-byte entries, the tag first).
fn ifd0_has_tag<R: Read + Seek>(r: &mut R, head: &[u8], tag: u16) -> std::io::Result<bool> {
    let little = head.starts_with(b"II");
    let u16_of = |b: [u8; 2]| if little { u16::from_le_bytes(b) } else { u16::from_be_bytes(b) };
    let Some(offset) = head.get(4..8).map(|b| {
        let b = [b[0], b[1], b[2], b[3]];
        if little { u32::from_le_bytes(b) } else { u32::from_be_bytes(b) }
    }) else {
        return Ok(false);
    };
    r.seek(SeekFrom::Start(u64::from(offset)))?;
    let mut count = [0u8; 2];
    if read_up_to(r, &mut count)? < 2 {
        return Ok(false);
    }
    let count = u64::from(u16_of(count)).min(MAX_IFD_ENTRIES) as usize;
    let mut entries = vec![0u8; 12 * count];
    let n = read_up_to(r, &mut entries)?;
    Ok(entries[..n].chunks_exact(12).any(|e| u16_of([e[0], e[1]]) == tag))
}

/// Reads as many bytes as fit into `buf` (fewer at end of file); returns how many.
pub(super) fn read_up_to(reader: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match reader.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal little-endian TIFF: header, IFD0 at byte 8 with the given tags.
    fn tiff(tags: &[u16]) -> Vec<u8> {
        let mut b = b"II*\0\x08\0\0\0".to_vec();
        b.extend((tags.len() as u16).to_le_bytes());
        for t in tags {
            b.extend(t.to_le_bytes());
            b.extend([3, 0, 1, 0, 0, 0, 0, 0, 0, 0]);
        }
        b.extend([0; 4]);
        b
    }

    #[test]
    fn containers_are_known_by_their_magic_numbers() {
        assert_eq!(sniff_bytes(&[0xff, 0xd8, 0xff, 0xe0]), Some(FileFormat::Jpeg));
        assert_eq!(sniff_bytes(b"\x89PNG\r\n\x1a\n"), Some(FileFormat::Png));
        assert_eq!(sniff_bytes(b"#?RADIANCE\n"), Some(FileFormat::Radiance));
        assert_eq!(sniff_bytes(b"IIRO\x08\0\0\0"), Some(FileFormat::Orf));
        assert_eq!(sniff_bytes(b"MMOR\0\0\0\x08"), Some(FileFormat::Orf));
        assert_eq!(sniff_bytes(b"FUJIFILM"), None);
        assert_eq!(sniff_bytes(b""), None);
    }

    #[test]
    fn a_tiff_is_a_dng_when_ifd0_has_dng_version_and_a_cr2_by_its_marker() {
        assert_eq!(sniff_bytes(&tiff(&[256, 257, 50706])), Some(FileFormat::Dng));
        assert_eq!(sniff_bytes(&tiff(&[256, 257, 262])), Some(FileFormat::Tiff));
        let mut cr2 = b"II*\0\x10\0\0\0CR\x02\0\0\0\0\0".to_vec();
        cr2.extend([0; 8]);
        assert_eq!(sniff_bytes(&cr2), Some(FileFormat::Cr2));
        // Big-endian DNG; an IFD offset past the end is a plain TIFF, not an error.
        let mut be = b"MM\0*\0\0\0\x08\0\x01".to_vec();
        be.extend([0xc6, 0x12, 0, 1, 0, 0, 0, 4, 1, 4, 0, 0]);
        assert_eq!(sniff_bytes(&be), Some(FileFormat::Dng));
        assert_eq!(sniff_bytes(b"II*\0\xff\xff\0\0"), Some(FileFormat::Tiff));
        assert_eq!(FileFormat::Dng.image_format(), Some(ImageFormat::Tiff));
        assert!(FileFormat::Dng.is_raw() && !FileFormat::Tiff.is_raw() && FileFormat::Rw2.image_format().is_none());
    }
}
