//! Single-part OpenEXR files as compositors expect them: the beauty as plain `R`, `G`, `B`, `A`
//! (colour premultiplied by alpha, OpenEXR's convention), then named layers `layer.R/G/B`
//! and single-channel AOVs such as `depth.Z` or `element.id`; standard header attributes
//! (chromaticities, software, the camera as `worldToCamera` and `worldToNDC`) and the render
//! settings as a string. Files are written in increasing scan-line order, so the same pixels
//! always give the same bytes whatever the number of threads that compressed them.

use std::path::Path;

use exr::meta::attribute::{AttributeValue, Chromaticities, Text};
use exr::prelude::*;
use glam::Vec3;

use crate::{atomic_write, Image};

/// One channel set to write.
pub enum Channels<'a> {
    /// The beauty: `R`, `G`, `B` from the image (already premultiplied: what the samples that
    /// hit nothing add is zero) and `A` its coverage.
    Beauty(&'a Image, &'a [f32]),
    /// A colour layer: `name.R`, `name.G`, `name.B`.
    Rgb(&'a str, &'a Image),
    /// A vector layer (normals), always 32-bit: `name.X`, `name.Y`, `name.Z`.
    Xyz(&'a str, &'a Image),
    /// One data channel with its full name (e.g. `depth.Z`), always 32-bit.
    Single(&'a str, &'a [f32]),
}

/// How the pixels are compressed (`--exr-compression`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compression {
    None,
    /// Lossless zlib over blocks of 16 scan lines (OpenEXR's ZIP).
    #[default]
    Zip,
    /// Lossless wavelet, good on noisy images.
    Piz,
    /// Lossy DCT (DreamWorks), level 45, on the channels OpenEXR's DWA takes for colour: those
    /// named R, G, B or Y (luminance) in any layer, so `normal.Y` too; the others lossless.
    Dwaa,
}

impl Compression {
    pub fn name(self) -> &'static str {
        match self {
            Compression::None => "none",
            Compression::Zip => "zip",
            Compression::Piz => "piz",
            Compression::Dwaa => "dwaa",
        }
    }

    fn encoding(self) -> exr::compression::Compression {
        match self {
            Compression::None => exr::compression::Compression::Uncompressed,
            Compression::Zip => exr::compression::Compression::ZIP16,
            Compression::Piz => exr::compression::Compression::PIZ,
            Compression::Dwaa => exr::compression::Compression::DWAA(None),
        }
    }
}

/// What the header says beyond the pixels.
#[derive(Clone, Debug, Default)]
pub struct Header {
    /// `software`: the program and its version.
    pub software: String,
    /// `renderSettings`: the options that made the image, as one string.
    pub settings: String,
    /// OpenEXR's camera matrices, row-major, for row vectors (`p · M`, Imath's convention).
    pub world_to_camera: Option<[f32; 16]>,
    pub world_to_ndc: Option<[f32; 16]>,
    /// `nearClipPlane` of the `worldToNDC` projection.
    pub near_clip: Option<f32>,
}

/// How to write a file.
#[derive(Clone, Debug, Default)]
pub struct Options {
    pub compression: Compression,
    /// Colour channels (the beauty, colour layers) as 16-bit half floats; data channels
    /// (depth, normals, ids) stay 32-bit.
    pub half: bool,
    pub header: Header,
}

/// Rec. 709 primaries and the D65 white point: the colour space radray's linear RGB is in.
const REC709: Chromaticities = Chromaticities { red: Vec2(0.64, 0.33), green: Vec2(0.30, 0.60), blue: Vec2(0.15, 0.06), white: Vec2(0.3127, 0.3290) };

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

/// Writes `channels` (all of `width x height`) as one single-part EXR file, atomically, with
/// the default options (ZIP, 32-bit, no header attributes beyond the chromaticities).
pub fn write(path: &Path, width: usize, height: usize, channels: &[Channels]) -> std::result::Result<(), ExrError> {
    write_with(path, width, height, channels, &Options::default())
}

/// Writes `channels` (all of `width x height`) as one single-part EXR file, atomically.
pub fn write_with(path: &Path, width: usize, height: usize, channels: &[Channels], options: &Options) -> std::result::Result<(), ExrError> {
    let mut list: Vec<AnyChannel<FlatSamples>> = Vec::new();
    let colour = |values: Vec<f32>| if options.half { FlatSamples::F16(values.into_iter().map(f16::from_f32).collect()) } else { FlatSamples::F32(values) };
    let plane = |img: &Image, c: usize| -> Vec<f32> { img.pixels.iter().map(|p| p[c]).collect() };
    let sized = |name: &str, n: usize| assert_eq!(n, width * height, "channel {name} has the wrong size");
    for ch in channels {
        match ch {
            Channels::Beauty(img, alpha) => {
                sized("A", alpha.len());
                sized("R", img.pixels.len());
                for (c, s) in ["R", "G", "B"].iter().enumerate() {
                    list.push(AnyChannel::new(*s, colour(plane(img, c))));
                }
                list.push(AnyChannel::new("A", colour(alpha.to_vec())));
            }
            Channels::Rgb(name, img) => {
                sized(name, img.pixels.len());
                for (c, s) in ["R", "G", "B"].iter().enumerate() {
                    list.push(AnyChannel::new(format!("{name}.{s}").as_str(), colour(plane(img, c))));
                }
            }
            Channels::Xyz(name, img) => {
                sized(name, img.pixels.len());
                for (c, s) in ["X", "Y", "Z"].iter().enumerate() {
                    list.push(AnyChannel::new(format!("{name}.{s}").as_str(), FlatSamples::F32(plane(img, c))));
                }
            }
            Channels::Single(name, data) => {
                sized(name, data.len());
                list.push(AnyChannel::new(*name, FlatSamples::F32(data.to_vec())));
            }
        }
    }
    let h = &options.header;
    let mut attributes = LayerAttributes::default();
    attributes.software_name = (!h.software.is_empty()).then(|| Text::from(h.software.as_str()));
    attributes.world_to_camera = h.world_to_camera;
    attributes.world_to_normalized_device = h.world_to_ndc;
    attributes.near_clip_plane = h.near_clip;
    // One custom attribute at most: the crate keeps them in a hash map, whose order would
    // change the bytes from run to run.
    if !h.settings.is_empty() {
        attributes.other.insert(Text::from("renderSettings"), AttributeValue::Text(Text::from(h.settings.as_str())));
    }
    let encoding = Encoding { compression: options.compression.encoding(), blocks: Blocks::ScanLines, line_order: LineOrder::Increasing };
    let layer = Layer::new((width, height), attributes, encoding, AnyChannels::sort(SmallVec::from_vec(list)));
    let mut image = exr::image::Image::from_layer(layer);
    image.attributes.chromaticities = Some(REC709);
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

/// The RGB image of `layer` (channels `layer.R/G/B`); an empty layer name reads plain `R/G/B`,
/// and so does `combined` where the file has no `combined.R` (radray writes its combined image
/// as the beauty).
pub fn read_layer(path: &Path, layer: &str) -> std::result::Result<Image, ExrError> {
    let (width, height, channels) = read_channels(path)?;
    let plain = layer.is_empty() || (layer == "combined" && !channels.iter().any(|(n, _)| n == "combined.R"));
    let name = |s: &str| if plain { s.to_string() } else { format!("{layer}.{s}") };
    let find = |s: &str| channels.iter().find(|(n, _)| *n == name(s)).map(|(_, d)| d);
    let (Some(r), Some(g), Some(b)) = (find("R"), find("G"), find("B")) else {
        let names: Vec<&str> = channels.iter().map(|(n, _)| n.as_str()).collect();
        return Err(ExrError { path: path.display().to_string(), message: format!("has no layer '{layer}' (channels: {})", names.join(", ")) });
    };
    let pixels = (0..width * height).map(|i| Vec3::new(r[i], g[i], b[i])).collect();
    Ok(Image { width, height, pixels })
}
