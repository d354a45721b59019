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
    /// `radray`: what identifies the image for `radray merge` and `--skip-existing` (the
    /// fingerprint of its scene, solution and settings), as `key=value` words.
    pub radray: String,
}

/// The rows of a frame a file holds: its data window is rows `y0..y0 + height` of a display
/// window `full_height` rows high (and as wide as the data).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Band {
    pub y0: usize,
    pub full_height: usize,
}

/// How to write a file.
#[derive(Clone, Debug, Default)]
pub struct Options {
    pub compression: Compression,
    /// Colour channels (the beauty, colour layers) as 16-bit half floats; data channels
    /// (depth, normals, ids) stay 32-bit.
    pub half: bool,
    pub header: Header,
    /// A band of a larger frame (`--tile`); the whole frame if `None`.
    pub band: Option<Band>,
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
    let mut attributes = LayerAttributes::default();
    let h = &options.header;
    attributes.software_name = (!h.software.is_empty()).then(|| Text::from(h.software.as_str()));
    attributes.world_to_camera = h.world_to_camera;
    attributes.world_to_normalized_device = h.world_to_ndc;
    attributes.near_clip_plane = h.near_clip;
    // One custom attribute in each of the crate's two maps at most: it keeps them in hash
    // maps, whose order would change the bytes from run to run.
    if !h.settings.is_empty() {
        attributes.other.insert(Text::from("renderSettings"), AttributeValue::Text(Text::from(h.settings.as_str())));
    }
    let encoding = Encoding { compression: options.compression.encoding(), blocks: Blocks::ScanLines, line_order: LineOrder::Increasing };
    let band = options.band.unwrap_or(Band { y0: 0, full_height: height });
    attributes.layer_position = Vec2(0, band.y0 as i32);
    let layer = Layer::new((width, height), attributes, encoding, AnyChannels::sort(SmallVec::from_vec(list)));
    let mut image = exr::image::Image::from_layer(layer);
    image.attributes.display_window = IntegerBounds::from_dimensions((width, band.full_height));
    image.attributes.chromaticities = Some(REC709);
    if !h.radray.is_empty() {
        image.attributes.other.insert(Text::from(RADRAY_ATTRIBUTE), AttributeValue::Text(Text::from(h.radray.as_str())));
    }
    write_image(path, &image)
}

/// The name of the header attribute [`Header::radray`] is written to.
pub const RADRAY_ATTRIBUTE: &str = "radray";

type FlatImage = exr::image::Image<Layer<AnyChannels<FlatSamples>>>;

fn write_image(path: &Path, image: &FlatImage) -> std::result::Result<(), ExrError> {
    let located = |message: String| ExrError { path: path.display().to_string(), message };
    atomic_write(path, |tmp| image.write().to_file(tmp).map_err(|e| located(format!("cannot write: {e}")))).map_err(|e| if e.path.is_empty() { located(e.message) } else { e })
}

/// A whole EXR file read back with every channel and attribute, for [`merge_bands`].
pub struct ExrFile {
    pub path: std::path::PathBuf,
    image: FlatImage,
}

impl ExrFile {
    pub fn read(path: &Path) -> std::result::Result<ExrFile, ExrError> {
        let located = |message: String| ExrError { path: path.display().to_string(), message };
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .from_file(path)
            .map_err(|e| located(format!("cannot read as OpenEXR: {e}")))?;
        Ok(ExrFile { path: path.to_path_buf(), image })
    }

    /// The display window's size: the whole frame's.
    pub fn display_size(&self) -> (usize, usize) {
        let d = self.image.attributes.display_window;
        (d.size.width(), d.size.height())
    }

    /// The data window: its top-left corner relative to the display window's, and its size.
    pub fn data_window(&self) -> ((i64, i64), (usize, usize)) {
        let d = self.image.attributes.display_window.position;
        let p = self.image.layer_data.attributes.layer_position;
        let s = self.image.layer_data.size;
        ((p.x() as i64 - d.x() as i64, p.y() as i64 - d.y() as i64), (s.width(), s.height()))
    }

    /// A text attribute of the header (custom ones such as `renderSettings` or `radray`).
    pub fn text_attribute(&self, name: &str) -> Option<String> {
        text_in(&self.image.layer_data.attributes.other, &self.image.attributes.other, name)
    }

    /// Each channel's name and its sample type (`f16`, `f32` or `u32`).
    pub fn channels(&self) -> Vec<(String, &'static str)> {
        let kind = |s: &FlatSamples| match s {
            FlatSamples::F16(_) => "f16",
            FlatSamples::F32(_) => "f32",
            FlatSamples::U32(_) => "u32",
        };
        self.image.layer_data.channel_data.list.iter().map(|c| (c.name.to_string(), kind(&c.sample_data))).collect()
    }

    /// The RGB image of `layer` (channels `layer.R/G/B`); an empty layer name reads plain
    /// `R/G/B`, and so does `combined` where the file has no `combined.R` (radray writes its
    /// combined image as the beauty).
    pub fn layer(&self, layer: &str) -> std::result::Result<Image, ExrError> {
        let list = &self.image.layer_data.channel_data.list;
        let plain = layer.is_empty() || (layer == "combined" && !list.iter().any(|c| c.name.to_string() == "combined.R"));
        let name = |s: &str| if plain { s.to_string() } else { format!("{layer}.{s}") };
        let find = |s: &str| list.iter().find(|c| c.name.to_string() == name(s)).map(|c| c.sample_data.values_as_f32().collect::<Vec<f32>>());
        let (Some(r), Some(g), Some(b)) = (find("R"), find("G"), find("B")) else {
            let names: Vec<String> = list.iter().map(|c| c.name.to_string()).collect();
            return Err(ExrError { path: self.path.display().to_string(), message: format!("has no layer '{layer}' (channels: {})", names.join(", ")) });
        };
        let size = self.image.layer_data.size;
        let pixels = (0..size.width() * size.height()).map(|i| Vec3::new(r[i], g[i], b[i])).collect();
        Ok(Image { width: size.width(), height: size.height(), pixels })
    }

    fn compression(&self) -> exr::compression::Compression {
        self.image.layer_data.encoding.compression
    }
}

/// Writes the bands `files` (each a data window of full rows of one display window, together
/// covering it once, with the same channels, sample types and compression) as one file whose
/// data window is the whole display window, with the header of the band at the top. Its
/// pixels are the bands' bit for bit; its header is the one a render of the whole frame writes.
/// Returns the file written.
pub fn merge_bands(files: &[ExrFile], out: &Path) -> std::result::Result<ExrFile, ExrError> {
    let fail = |file: &ExrFile, message: String| ExrError { path: file.path.display().to_string(), message };
    let Some(first) = files.first() else { return Err(ExrError { path: out.display().to_string(), message: "no bands to merge".into() }) };
    let (width, height) = first.display_size();
    let mut order: Vec<&ExrFile> = files.iter().collect();
    order.sort_by_key(|f| f.data_window().0 .1);
    let mut next_row = 0i64;
    for f in &order {
        let ((x, y), (w, h)) = f.data_window();
        if f.display_size() != (width, height) {
            let (dw, dh) = f.display_size();
            return Err(fail(f, format!("is a band of a {dw}x{dh} frame, not of {width}x{height} as {} is", first.path.display())));
        }
        if x != 0 || w != width {
            return Err(fail(f, format!("its data window is not whole rows of the {width}-pixel-wide frame (it starts at x = {x} and is {w} wide)")));
        }
        if y != next_row {
            return Err(if y > next_row { fail(f, format!("rows {next_row}..{y} of the frame are in none of the bands given")) } else { fail(f, format!("its rows {y}..{} overlap another band's", y + h as i64)) });
        }
        if f.channels() != first.channels() {
            return Err(fail(f, format!("has other channels than {}", first.path.display())));
        }
        if f.compression() != first.compression() {
            return Err(fail(f, format!("is compressed otherwise than {}", first.path.display())));
        }
        next_row = y + h as i64;
    }
    if next_row != height as i64 {
        return Err(fail(order[order.len() - 1], format!("the bands end at row {next_row} of the frame's {height}: the rest are in none of the bands given")));
    }
    let top = &order[0].image;
    let mut list: Vec<AnyChannel<FlatSamples>> = Vec::new();
    for (c, channel) in top.layer_data.channel_data.list.iter().enumerate() {
        let mut samples = channel.sample_data.clone();
        for f in &order[1..] {
            match (&mut samples, &f.image.layer_data.channel_data.list[c].sample_data) {
                (FlatSamples::F16(a), FlatSamples::F16(b)) => a.extend_from_slice(b),
                (FlatSamples::F32(a), FlatSamples::F32(b)) => a.extend_from_slice(b),
                (FlatSamples::U32(a), FlatSamples::U32(b)) => a.extend_from_slice(b),
                _ => return Err(fail(f, format!("channel {} has another sample type than {}'s", channel.name, first.path.display()))),
            }
        }
        list.push(AnyChannel { name: channel.name.clone(), sample_data: samples, quantize_linearly: channel.quantize_linearly, sampling: channel.sampling });
    }
    let mut attributes = top.layer_data.attributes.clone();
    attributes.layer_position = top.attributes.display_window.position;
    let mut image_attributes = top.attributes.clone();
    // Read back, every custom attribute is the layer's; the radray one was written with the
    // image's, and goes back there (one to each map keeps the bytes the same run to run).
    if let Some(v) = attributes.other.remove(&Text::from(RADRAY_ATTRIBUTE)) {
        image_attributes.other.insert(Text::from(RADRAY_ATTRIBUTE), v);
    }
    let layer = Layer::new((width, height), attributes, top.layer_data.encoding, AnyChannels { list: SmallVec::from_vec(list) });
    let image = exr::image::Image::new(image_attributes, layer);
    write_image(out, &image)?;
    Ok(ExrFile { path: out.to_path_buf(), image })
}

/// The text of custom attribute `name` in either of a header's two maps.
fn text_in(own: &std::collections::HashMap<Text, AttributeValue>, shared: &std::collections::HashMap<Text, AttributeValue>, name: &str) -> Option<String> {
    let key = Text::from(name);
    match own.get(&key).or_else(|| shared.get(&key)) {
        Some(AttributeValue::Text(t)) => Some(t.to_string()),
        _ => None,
    }
}

/// `image` as a file written with `half` stores it: each channel rounded to a 16-bit float.
pub fn as_half(image: &Image) -> Image {
    let round = |v: f32| f16::from_f32(v).to_f32();
    Image { width: image.width, height: image.height, pixels: image.pixels.iter().map(|p| Vec3::new(round(p.x), round(p.y), round(p.z))).collect() }
}

/// A text attribute of a file's header, read without its pixels; `None` if the file cannot be
/// read as OpenEXR or has no such text.
pub fn read_header_text(path: &Path, name: &str) -> Option<String> {
    let meta = exr::meta::MetaData::read_from_file(path, false).ok()?;
    meta.headers.iter().find_map(|h| text_in(&h.own_attributes.other, &h.shared_attributes.other, name))
}

/// Every channel of a single-part EXR file, by name, as f32 planes; and the size.
pub fn read_channels(path: &Path) -> std::result::Result<(usize, usize, Vec<(String, Vec<f32>)>), ExrError> {
    let image = ExrFile::read(path)?.image;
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

/// The RGB image of `layer` in the file at `path` ([`ExrFile::layer`]).
pub fn read_layer(path: &Path, layer: &str) -> std::result::Result<Image, ExrError> {
    ExrFile::read(path)?.layer(layer)
}
