//! Texture images: found beside the model (or inside a glTF) and decoded
//! (PNG, JPEG) into the mesh view's [`TextureImage`]. A texture that cannot
//! be found or decoded is a note; the model is drawn without it.

use std::sync::Arc;

use meshlight_ply::TextureImage;

use crate::SideFiles;

/// The largest side a texture may have, in texels: a 16K image is 1 GiB of
/// RGBA, and no GPU samples a larger one.
pub const MAX_SIDE: u32 = 16384;

/// Decodes PNG or JPEG `bytes` (named `name` in messages).
///
/// # Errors
/// Why not, in words: an unknown format, a corrupt image, or a side over
/// [`MAX_SIDE`] (checked from its header, before the pixels are decoded).
pub fn decode(name: &str, bytes: &[u8], v_up: bool) -> Result<TextureImage, String> {
    let reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| e.to_string())?;
    if reader.format().is_none() {
        return Err("not a PNG or JPEG image".into());
    }
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_SIDE);
    limits.max_image_height = Some(MAX_SIDE);
    limits.max_alloc = Some(u64::from(MAX_SIDE) * u64::from(MAX_SIDE) * 4);
    let mut reader = reader;
    reader.limits(limits);
    let img = reader.decode().map_err(|e| e.to_string())?.into_rgba8();
    let (width, height) = img.dimensions();
    if width == 0 || height == 0 {
        return Err("an image of no texels".into());
    }
    Ok(TextureImage {
        name: name.to_owned(),
        width,
        height,
        rgba: img.into_raw(),
        v_up,
    })
}

/// Reads the texture a model names (`name`, as it spells it) through
/// `side` and decodes it; on failure, a note saying so and `None`.
pub(crate) fn load(
    name: &str,
    side: SideFiles<'_>,
    v_up: bool,
    notes: &mut Vec<String>,
) -> Option<Arc<TextureImage>> {
    let spelled = name.replace('\\', "/");
    let bytes = match side(&spelled) {
        Ok(b) => b,
        Err(e) => {
            notes.push(format!(
                "texture '{name}' could not be read ({e}); the faces that use it are drawn without it"
            ));
            return None;
        }
    };
    match decode(&spelled, &bytes, v_up) {
        Ok(t) => Some(Arc::new(t)),
        Err(e) => {
            notes.push(format!(
                "texture '{name}' could not be decoded ({e}); the faces that use it are drawn without it"
            ));
            None
        }
    }
}

/// `image` as PNG bytes, its rows in OBJ's order: an image whose `v = 0`
/// is its top row (glTF) is flipped, so that the same uvs find the same
/// texels in a file whose `v = 0` is the bottom row (OBJ, PLY).
///
/// # Errors
/// The encoder's, in words (an image whose texel count does not match its
/// size).
pub fn png_v_up(image: &TextureImage) -> Result<Vec<u8>, String> {
    let row = 4 * image.width as usize;
    let flipped;
    let rgba: &[u8] = if image.v_up {
        &image.rgba
    } else {
        flipped = image
            .rgba
            .chunks_exact(row.max(1))
            .rev()
            .flatten()
            .copied()
            .collect::<Vec<u8>>();
        &flipped
    };
    let mut out = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut out),
        rgba,
        image.width,
        image.height,
        image::ExtendedColorType::Rgba8,
    )
    .map_err(|e| e.to_string())?;
    Ok(out)
}
