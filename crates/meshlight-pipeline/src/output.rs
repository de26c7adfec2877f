//! Image encoding (PNG and JPEG), in one place for every front end.

use std::io::Write;
use std::path::Path;

use meshlight_raster::Image;

use crate::{PipelineError, WriteError};

/// Encodes an image as an 8-bit RGB PNG (the alpha channel, always opaque,
/// is left out), with fast compression: the bytes `render` writes.
///
/// # Errors
/// When the encoder fails (an image whose size does not match its pixels).
pub fn encode_png(image: &Image) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::with_capacity(image.rgba.len() / 2 + 1024);
    encode_into(image, &mut out)?;
    Ok(out)
}

/// The image's RGB bytes, its alpha (always opaque) left out: what both
/// encoders take.
fn rgb_of(image: &Image) -> Vec<u8> {
    image
        .rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect()
}

fn encode_into(image: &Image, out: &mut impl Write) -> Result<(), png::EncodingError> {
    let rgb = rgb_of(image);
    let mut enc = png::Encoder::new(out, image.width, image.height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    let mut writer = enc.write_header()?;
    writer.write_image_data(&rgb)?;
    writer.finish()
}

/// An image file's format, chosen by the output's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// 8-bit RGB PNG ([`encode_png`]): `.png`, or no extension.
    Png,
    /// Baseline JPEG at quality [`JPEG_QUALITY`]: `.jpg` or `.jpeg`.
    Jpeg,
}

/// The JPEG quality `render` writes (of 100).
pub const JPEG_QUALITY: u8 = 92;

impl ImageFormat {
    /// The format for an output path, by its extension (any case); a path
    /// without one (or `-`, stdout) is PNG.
    ///
    /// # Errors
    /// An unknown extension, with the known ones, for a usage error.
    pub fn for_path(path: &Path) -> Result<ImageFormat, String> {
        let Some(ext) = path.extension() else {
            return Ok(ImageFormat::Png);
        };
        match ext.to_string_lossy().to_ascii_lowercase().as_str() {
            "png" => Ok(ImageFormat::Png),
            "jpg" | "jpeg" => Ok(ImageFormat::Jpeg),
            other => Err(format!(
                "{}: unknown image extension .{other}; known: .png, .jpg, .jpeg",
                path.display()
            )),
        }
    }
}

/// Encodes an image in a format.
///
/// # Errors
/// When the encoder fails (an image whose size does not match its pixels).
pub fn encode_image(image: &Image, format: ImageFormat) -> Result<Vec<u8>, WriteError> {
    let mut out = Vec::with_capacity(image.rgba.len() / 2 + 1024);
    encode_as(image, format, &mut out)?;
    Ok(out)
}

fn encode_as(image: &Image, format: ImageFormat, out: &mut impl Write) -> Result<(), WriteError> {
    match format {
        ImageFormat::Png => Ok(encode_into(image, out)?),
        ImageFormat::Jpeg => {
            let rgb = rgb_of(image);
            let (w, h) = (
                u16::try_from(image.width).map_err(|_| jpeg_too_big())?,
                u16::try_from(image.height).map_err(|_| jpeg_too_big())?,
            );
            let enc = jpeg_encoder::Encoder::new(out, JPEG_QUALITY);
            Ok(enc.encode(&rgb, w, h, jpeg_encoder::ColorType::Rgb)?)
        }
    }
}

fn jpeg_too_big() -> WriteError {
    WriteError::Io(std::io::Error::other(
        "JPEG images are at most 65535 pixels wide and high",
    ))
}

/// Writes an image as [`encode_png`]'s bytes; see [`write_image`].
///
/// # Errors
/// [`PipelineError::Write`] with the step that failed.
pub fn write_png(image: &Image, path: &Path) -> Result<(), PipelineError> {
    write_image(image, path, ImageFormat::Png)
}

/// Writes an image in a format by the rules of [`meshlight_ply::output`]:
/// through a temporary file beside `path`, renamed into place, so a failed
/// write never leaves half a file; a device or FIFO is written straight
/// through, and a symbolic link keeps pointing at the file it names.
///
/// # Errors
/// [`PipelineError::Write`] with the step that failed.
pub fn write_image(image: &Image, path: &Path, format: ImageFormat) -> Result<(), PipelineError> {
    write_with(path, |w| encode_as(image, format, w))
}

/// Writes bytes encoded already ([`encode_png`], [`encode_image`]) by the
/// rules of [`write_image`]: a batch encodes on its cores and leaves the
/// file system's waits (the sync before the rename) to a thread of its own.
///
/// # Errors
/// [`PipelineError::Write`] with the step that failed.
pub fn write_encoded(bytes: &[u8], path: &Path) -> Result<(), PipelineError> {
    write_with(path, |w| w.write_all(bytes).map_err(WriteError::Io))
}

fn write_with(
    path: &Path,
    produce: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> Result<(), WriteError>,
) -> Result<(), PipelineError> {
    use meshlight_ply::output::{OutputSource, OutputStep, write_output};
    write_output(path, produce).map_err(|e| PipelineError::Write {
        path: path.to_path_buf(),
        source: match (e.step, e.source) {
            (_, OutputSource::Produce(err)) => err,
            (OutputStep::Rename, OutputSource::Io(source)) => WriteError::Rename {
                from: e.path,
                to: path.to_path_buf(),
                source,
            },
            (OutputStep::Write, OutputSource::Io(source)) => WriteError::Io(source),
            (_, OutputSource::Io(source)) => WriteError::Create {
                path: e.path,
                source,
            },
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image() -> Image {
        // 3 x 2: every pixel different, alpha varying (it must be dropped).
        let rgba = (0..6u8)
            .flat_map(|i| [i * 40, 255 - i * 40, i * 7 + 1, 100 + i])
            .collect();
        Image {
            width: 3,
            height: 2,
            rgba,
        }
    }

    fn decode(bytes: &[u8]) -> (png::OutputInfo, Vec<u8>) {
        let mut dec = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .expect("header");
        let mut buf = vec![0; dec.output_buffer_size().expect("size")];
        let info = dec.next_frame(&mut buf).expect("data");
        buf.truncate(info.buffer_size());
        (info, buf)
    }

    #[test]
    fn png_holds_the_rgb_of_every_pixel() {
        let img = image();
        let (info, rgb) = decode(&encode_png(&img).expect("encode"));
        assert_eq!((info.width, info.height), (3, 2));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        let want = rgb_of(&img);
        assert_eq!(rgb, want);
    }

    #[test]
    fn write_png_writes_the_encoded_bytes_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().expect("dir");
        let path = dir.path().join("out.png");
        std::fs::write(&path, b"old").expect("old");
        write_png(&image(), &path).expect("write");
        assert_eq!(
            std::fs::read(&path).expect("read"),
            encode_png(&image()).expect("encode")
        );
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .expect("list")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("out.png")]);
        // A directory that does not exist: an error naming the file, nothing left.
        let missing = dir.path().join("no/such/out.png");
        let err = write_png(&image(), &missing).expect_err("no directory");
        assert!(err.to_string().contains("out.png"), "{err}");
    }

    #[test]
    fn write_encoded_writes_the_bytes_as_write_png_does() {
        let dir = tempfile::tempdir().expect("dir");
        let (a, b) = (dir.path().join("a.png"), dir.path().join("b.png"));
        std::fs::write(&b, b"old").expect("old");
        write_png(&image(), &a).expect("write_png");
        write_encoded(&encode_png(&image()).expect("encode"), &b).expect("write_encoded");
        assert_eq!(std::fs::read(&a).expect("a"), std::fs::read(&b).expect("b"));
        let mut names: Vec<_> = std::fs::read_dir(dir.path())
            .expect("list")
            .map(|e| e.expect("entry").file_name())
            .collect();
        names.sort();
        assert_eq!(names, ["a.png", "b.png"]);
        let missing = dir.path().join("no/such/out.png");
        let err = write_encoded(b"x", &missing).expect_err("no directory");
        assert!(err.to_string().contains("out.png"), "{err}");
    }

    #[test]
    fn the_extension_picks_the_format_and_an_unknown_one_is_refused() {
        for (path, want) in [
            ("a.png", ImageFormat::Png),
            ("a.PNG", ImageFormat::Png),
            ("a", ImageFormat::Png),
            ("-", ImageFormat::Png),
            ("a.jpg", ImageFormat::Jpeg),
            ("dir.v2/a.JPEG", ImageFormat::Jpeg),
        ] {
            assert_eq!(ImageFormat::for_path(Path::new(path)), Ok(want), "{path}");
        }
        let err = ImageFormat::for_path(Path::new("a.bmp")).unwrap_err();
        assert!(
            err.contains(".bmp") && err.contains(".png") && err.contains(".jpg"),
            "{err}"
        );
    }

    #[test]
    fn jpeg_holds_the_picture_within_its_loss() {
        // A smooth 64 x 48 gradient: JPEG keeps it to a few levels.
        let (w, h) = (64u32, 48u32);
        let rgba: Vec<u8> = (0..w * h)
            .flat_map(|i| {
                let (x, y) = (i % w, i / w);
                [(x * 4) as u8, (y * 5) as u8, 128, 255]
            })
            .collect();
        let img = Image {
            width: w,
            height: h,
            rgba,
        };
        let bytes = encode_image(&img, ImageFormat::Jpeg).expect("encode");
        assert_eq!(&bytes[..2], [0xff, 0xd8], "a JPEG's start of image");
        let mut dec = jpeg_decoder::Decoder::new(std::io::Cursor::new(&bytes));
        let rgb = dec.decode().expect("decode");
        let info = dec.info().expect("info");
        assert_eq!((u32::from(info.width), u32::from(info.height)), (w, h));
        let want = rgb_of(&img);
        let mean = rgb
            .iter()
            .zip(&want)
            .map(|(a, b)| f64::from(a.abs_diff(*b)))
            .sum::<f64>()
            / want.len() as f64;
        assert!(mean < 2.0, "mean difference {mean}");
    }
}
