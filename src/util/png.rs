//! 8-bit RGB PNG output, atomic (the pictures of `lidar::images`, BEV masks, `segment`).

use crate::error::{Error, Result};
use image::ImageEncoder;
use std::path::Path;

/// Writes 8-bit RGB pixels (row-major, top row first) as a PNG, atomically.
pub fn write_rgb_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<()> {
    if rgb.len() != (width as usize) * (height as usize) * 3 {
        return Err(Error::Invalid(format!(
            "{}: {} bytes for a {width} × {height} RGB picture",
            path.display(),
            rgb.len()
        )));
    }
    super::fsio::write_atomic_with(path, |w| {
        image::codecs::png::PngEncoder::new(w)
            .write_image(rgb, width, height, image::ColorType::Rgb8)
            .map_err(std::io::Error::other)
    })
}
