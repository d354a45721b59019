//! Single-part OpenEXR files with named layers: channels `layer.R/G/B` (32-bit float), plus
//! single-channel AOVs such as `depth.Z` or `element.id`.

use std::path::Path;

use exr::prelude::*;
use glam::Vec3;

use crate::{atomic_write, Image};

/// One channel set to write: an RGB layer or a single named channel.
pub enum Channels<'a> {
    /// Writes `name.R`, `name.G`, `name.B`.
    Rgb(&'a str, &'a Image),
    /// Writes `name.X`, `name.Y`, `name.Z` from a vector image (normals).
    Xyz(&'a str, &'a Image),
    /// Writes one channel with its full name (e.g. `depth.Z`).
    Single(&'a str, &'a [f32]),
}

/// Errors of EXR input and output, naming the file.
#[derive(Debug)]
pub struct ExrError {
    pub path: String,
    pub message: String,
}

impl std::fmt::Display for ExrError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path, self.message)
    }
}

impl std::error::Error for ExrError {}

impl From<std::io::Error> for ExrError {
    fn from(e: std::io::Error) -> Self {
        ExrError { path: String::new(), message: e.to_string() }
    }
}

/// Writes `channels` (all of `width x height`) as one single-part EXR file, atomically.
pub fn write(path: &Path, width: usize, height: usize, channels: &[Channels]) -> std::result::Result<(), ExrError> {
    let mut list: Vec<AnyChannel<FlatSamples>> = Vec::new();
    let plane = |img: &Image, c: usize| -> FlatSamples { FlatSamples::F32(img.pixels.iter().map(|p| p[c]).collect()) };
    for ch in channels {
        match ch {
            Channels::Rgb(name, img) | Channels::Xyz(name, img) => {
                assert!(img.width == width && img.height == height, "layer {name} has the wrong size");
                let suffixes = if matches!(ch, Channels::Rgb(..)) { ["R", "G", "B"] } else { ["X", "Y", "Z"] };
                for (c, s) in suffixes.iter().enumerate() {
                    list.push(AnyChannel::new(format!("{name}.{s}").as_str(), plane(img, c)));
                }
            }
            Channels::Single(name, data) => {
                assert_eq!(data.len(), width * height, "channel {name} has the wrong size");
                list.push(AnyChannel::new(*name, FlatSamples::F32(data.to_vec())));
            }
        }
    }
    let layer = Layer::new((width, height), LayerAttributes::default(), Encoding::FAST_LOSSLESS, AnyChannels::sort(SmallVec::from_vec(list)));
    let image = exr::image::Image::from_layer(layer);
    let located = |message: String| ExrError { path: path.display().to_string(), message };
    atomic_write(path, |tmp| image.write().to_file(tmp).map_err(|e| located(format!("cannot write: {e}")))).map_err(|e| if e.path.is_empty() { located(e.message) } else { e })
}

/// Every channel of a single-part EXR file, by name, as f32 planes; and the size.
pub fn read_channels(path: &Path) -> std::result::Result<(usize, usize, Vec<(String, Vec<f32>)>), ExrError> {
    let located = |message: String| ExrError { path: path.display().to_string(), message };
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| located(format!("cannot read as OpenEXR: {e}")))?;
    let size = image.layer_data.size;
    let channels = image
        .layer_data
        .channel_data
        .list
        .iter()
        .map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect()))
        .collect();
    Ok((size.width(), size.height(), channels))
}

/// The RGB image of `layer` (channels `layer.R/G/B`); an empty layer name reads plain `R/G/B`.
pub fn read_layer(path: &Path, layer: &str) -> std::result::Result<Image, ExrError> {
    let (width, height, channels) = read_channels(path)?;
    let name = |s: &str| if layer.is_empty() { s.to_string() } else { format!("{layer}.{s}") };
    let find = |s: &str| channels.iter().find(|(n, _)| *n == name(s)).map(|(_, d)| d);
    let (Some(r), Some(g), Some(b)) = (find("R"), find("G"), find("B")) else {
        let names: Vec<&str> = channels.iter().map(|(n, _)| n.as_str()).collect();
        return Err(ExrError { path: path.display().to_string(), message: format!("has no layer '{layer}' (channels: {})", names.join(", ")) });
    };
    let pixels = (0..width * height).map(|i| Vec3::new(r[i], g[i], b[i])).collect();
    Ok(Image { width, height, pixels })
}
