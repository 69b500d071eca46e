//! LDR frame reading: stored integer types are kept (no float copy), grey/alpha layouts become
//! RGB, and damaged or non-image files give errors naming the file.

use luxcheck::raw::ldr::{read_stored_frame, StoredPixels};

#[test]
fn sixteen_bit_png_stays_u16() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.png");
    let img = image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::from_fn(3, 2, |x, y| image::Rgb([x as u16 * 1000, y as u16 * 30000, 65535]));
    img.save(&p).unwrap();
    let f = read_stored_frame(&p).unwrap();
    assert_eq!((f.width, f.height), (3, 2));
    let StoredPixels::U16(v) = &f.pixels else { panic!("expected u16, got {:?}", f.pixels) };
    assert_eq!(&v[..6], &[0, 0, 65535, 1000, 0, 65535]);
    assert_eq!(f.pixels.max_code(), Some(65535));
    assert_eq!(f.pixels.value(2), 1.0);
}

#[test]
fn grey_and_alpha_become_rgb() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("g.png");
    image::GrayImage::from_pixel(2, 2, image::Luma([77])).save(&g).unwrap();
    assert_eq!(read_stored_frame(&g).unwrap().pixels, StoredPixels::U8(vec![77; 12]));
    let a = dir.path().join("a.png");
    image::RgbaImage::from_pixel(1, 1, image::Rgba([1, 2, 3, 4])).save(&a).unwrap();
    assert_eq!(read_stored_frame(&a).unwrap().pixels, StoredPixels::U8(vec![1, 2, 3]));
}

#[test]
fn jpeg_decodes_to_8_bit() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("flat.jpg");
    image::RgbImage::from_pixel(16, 16, image::Rgb([128, 128, 128])).save(&p).unwrap();
    let f = read_stored_frame(&p).unwrap();
    let StoredPixels::U8(v) = &f.pixels else { panic!() };
    // A flat grey survives JPEG (DC only) to within 1 code.
    assert!(v.iter().all(|&c| (127..=129).contains(&c)), "{:?}", &v[..6]);
}

#[test]
fn bad_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("notes.txt");
    std::fs::write(&p, "not an image").unwrap();
    let e = read_stored_frame(&p).unwrap_err().to_string();
    assert!(e.contains("notes.txt"), "{e}");
    let missing = dir.path().join("missing.png");
    let e = read_stored_frame(&missing).unwrap_err().to_string();
    assert!(e.contains("missing.png"), "{e}");
    let trunc = dir.path().join("trunc.png");
    let mut bytes = Vec::new();
    image::RgbImage::new(64, 64).write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png).unwrap();
    std::fs::write(&trunc, &bytes[..bytes.len() / 2]).unwrap();
    let e = read_stored_frame(&trunc).unwrap_err().to_string();
    assert!(e.contains("trunc.png") && !e.contains("panicked"), "{e}");
}
