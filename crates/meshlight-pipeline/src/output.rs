//! PNG encoding, in one place for every front end.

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

fn encode_into(image: &Image, out: &mut impl Write) -> Result<(), png::EncodingError> {
    let rgb: Vec<u8> = image
        .rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    let mut enc = png::Encoder::new(out, image.width, image.height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    let mut writer = enc.write_header()?;
    writer.write_image_data(&rgb)?;
    writer.finish()
}

/// Writes an image as [`encode_png`]'s bytes by the rules of
/// [`meshlight_ply::output`]: through a temporary file beside `path`,
/// renamed into place, so a failed write never leaves half a file; a
/// device or FIFO is written straight through, and a symbolic link keeps
/// pointing at the file it names.
///
/// # Errors
/// [`PipelineError::Write`] with the step that failed.
pub fn write_png(image: &Image, path: &Path) -> Result<(), PipelineError> {
    use meshlight_ply::output::{OutputSource, OutputStep, write_output};
    write_output(path, |w| encode_into(image, w)).map_err(|e| PipelineError::Write {
        path: path.to_path_buf(),
        source: match (e.step, e.source) {
            (_, OutputSource::Produce(png)) => WriteError::Png(png),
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
        let want: Vec<u8> = img
            .rgba
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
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
}
