//! Photos read from disk: PNG or JPEG (the format told by content), turned upright by their
//! EXIF orientation, to 8-bit RGB, with a size limit so that a huge image is refused before
//! it is decoded.

use std::path::Path;

use image::{DynamicImage, ImageDecoder, ImageReader, Limits, RgbImage};

use super::FileError;

/// Longest image side read (px).
pub const MAX_IMAGE_SIDE: u32 = 16_384;

/// Most memory one image's decoding may take (bytes).
pub const MAX_IMAGE_BYTES: u64 = 1 << 30;

fn limits() -> Limits {
    let mut l = Limits::default();
    l.max_image_width = Some(MAX_IMAGE_SIDE);
    l.max_image_height = Some(MAX_IMAGE_SIDE);
    l.max_alloc = Some(MAX_IMAGE_BYTES);
    l
}

fn decode<R: std::io::BufRead + std::io::Seek>(
    reader: ImageReader<R>,
    name: &str,
) -> Result<RgbImage, FileError> {
    let bad = |problem: String| FileError::invalid(name, problem);
    let mut reader = reader
        .with_guessed_format()
        .map_err(|e| FileError::io(name, e))?;
    if reader.format().is_none() {
        return Err(bad("not an image phrit reads (PNG or JPEG)".into()));
    }
    reader.limits(limits());
    let mut decoder = reader.into_decoder().map_err(|e| bad(describe(&e)))?;
    let orientation = decoder.orientation().ok();
    let (w, h) = decoder.dimensions();
    if w == 0 || h == 0 {
        return Err(bad(format!("a {w}×{h} image has no pixels")));
    }
    let mut img = DynamicImage::from_decoder(decoder).map_err(|e| bad(describe(&e)))?;
    if let Some(o) = orientation {
        img.apply_orientation(o);
    }
    Ok(img.to_rgb8())
}

/// Says what went wrong in words a user can act on.
fn describe(e: &image::ImageError) -> String {
    match e {
        image::ImageError::Limits(_) => format!(
            "the image is too large (phrit reads images up to {MAX_IMAGE_SIDE} px a side): {e}"
        ),
        image::ImageError::Unsupported(_) => format!("not an image phrit reads: {e}"),
        _ => format!("cannot decode the image (damaged or truncated?): {e}"),
    }
}

/// Reads a PNG or JPEG photo as upright RGB.
pub fn read_image(path: &Path) -> Result<RgbImage, FileError> {
    let name = path.display().to_string();
    let reader = ImageReader::open(path).map_err(|e| FileError::io(&name, e))?;
    decode(reader, &name)
}

/// Decodes a PNG or JPEG photo's bytes as upright RGB; `name` labels errors.
pub fn decode_image(bytes: &[u8], name: &str) -> Result<RgbImage, FileError> {
    decode(ImageReader::new(std::io::Cursor::new(bytes)), name)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(w: u32, h: u32) -> Vec<u8> {
        let mut bytes = Vec::new();
        RgbImage::new(w, h)
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .unwrap();
        bytes
    }

    #[test]
    fn a_png_reads_and_bad_bytes_say_what_they_are() {
        assert_eq!(
            decode_image(&png(3, 2), "a.png").unwrap().dimensions(),
            (3, 2)
        );
        let e = decode_image(b"hello", "a.txt").unwrap_err().to_string();
        assert!(e.starts_with("a.txt: not an image"), "{e}");
        let mut cut = png(64, 64);
        cut.truncate(cut.len() / 2);
        let e = decode_image(&cut, "cut.png").unwrap_err().to_string();
        assert!(e.starts_with("cut.png: cannot decode"), "{e}");
    }

    #[test]
    fn the_exif_orientation_turns_the_photo_upright() {
        let bytes = include_bytes!("../../fuzz/corpus/image/exif-rotated-24x32.jpg");
        // Stored 24 × 32, tagged "rotate 90° clockwise to view".
        assert_eq!(decode_image(bytes, "r.jpg").unwrap().dimensions(), (32, 24));
    }

    #[test]
    fn a_huge_image_is_refused_from_its_header() {
        // A PNG header claiming 20000 × 20000 pixels (its checksum redone), no data behind it.
        fn crc32(bytes: &[u8]) -> u32 {
            let mut c = !0u32;
            for &b in bytes {
                c ^= u32::from(b);
                for _ in 0..8 {
                    c = if c & 1 == 1 {
                        0xEDB8_8320 ^ (c >> 1)
                    } else {
                        c >> 1
                    };
                }
            }
            !c
        }
        let mut bytes = png(1, 1);
        bytes[16..20].copy_from_slice(&20_000u32.to_be_bytes());
        bytes[20..24].copy_from_slice(&20_000u32.to_be_bytes());
        let crc = crc32(&bytes[12..29]);
        bytes[29..33].copy_from_slice(&crc.to_be_bytes());
        let e = decode_image(&bytes, "huge.png").unwrap_err().to_string();
        assert!(e.contains("too large"), "{e}");
    }
}
