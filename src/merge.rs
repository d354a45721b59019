//! `radray merge`: puts the bands of a frame rendered with `--tile I/N` together into the EXR
//! and PNG previews a render of the whole frame writes, refusing bands of different renders.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use radray_image::exr_io::{ExrFile, RADRAY_ATTRIBUTE};

use crate::args::{Layer, MergeArgs};
use crate::output::check_output;
use crate::{farm, fingerprint, Log};

pub fn merge(args: MergeArgs, log: &Log) -> Result<()> {
    check_output(&args.output, "exr")?;
    if let Some(e) = args.exposure.filter(|e| !(e.is_finite() && *e > 0.0)) {
        bail!("--exposure {e} must be a finite number above 0");
    }
    let paths = if args.bands.is_empty() { bands_beside(&args.output)? } else { args.bands.clone() };
    let mut files = Vec::with_capacity(paths.len());
    for p in &paths {
        files.push(ExrFile::read(p)?);
    }
    // One render's bands: the same fingerprint in every header.
    let attribute = |f: &ExrFile| f.text_attribute(RADRAY_ATTRIBUTE).with_context(|| format!("{}: has no '{RADRAY_ATTRIBUTE}' header attribute: not a band radray rendered", f.path.display()));
    let print = |f: &ExrFile, attribute: &str| -> Result<String> {
        Ok(fingerprint::field(attribute, "fingerprint").with_context(|| format!("{}: its '{RADRAY_ATTRIBUTE}' attribute has no fingerprint", f.path.display()))?.to_string())
    };
    let top = attribute(&files[0])?;
    let first = print(&files[0], &top)?;
    for f in &files[1..] {
        let other = print(f, &attribute(f)?)?;
        if other != first {
            bail!("{}: is a band of another render than {} (fingerprint {other}, not {first}): a different scene, solution or setting; bands of one frame must come from one render", f.path.display(), files[0].path.display());
        }
    }
    let exposure = match args.exposure {
        Some(e) => e,
        None => fingerprint::field(&top, "exposure").and_then(|e| e.parse().ok()).unwrap_or(1.0),
    };
    let mut written: Vec<(PathBuf, radray_image::Pending)> = Vec::new();
    let result = write(&args.output, &files, exposure, &mut written);
    if result.is_err() {
        for (path, _) in &written {
            let _ = std::fs::remove_file(path);
        }
        return result;
    }
    drop(written);
    let (w, h) = files[0].display_size();
    log.info(format!("wrote {} ({w}x{h}) from {} band(s), with PNG previews beside it", args.output.display(), files.len()));
    if args.remove_bands {
        for f in &files {
            std::fs::remove_file(&f.path).with_context(|| format!("cannot remove the band {}", f.path.display()))?;
        }
        log.info(format!("removed the {} band file(s)", files.len()));
    }
    Ok(())
}

/// The frame and its previews, every file whole or none.
fn write(output: &Path, files: &[ExrFile], exposure: f32, written: &mut Vec<(PathBuf, radray_image::Pending)>) -> Result<()> {
    let merged = radray_image::exr_io::merge_bands(files, output)?;
    written.push((output.to_path_buf(), radray_image::Pending::new(output)));
    let channels: Vec<String> = merged.channels().into_iter().map(|(n, _)| n).collect();
    let mut images = Vec::new();
    for layer in Layer::PREVIEWED {
        let name = if layer == Layer::Combined { "R".to_string() } else { format!("{}.R", layer.name()) };
        if channels.contains(&name) {
            images.push((layer, merged.layer(if layer == Layer::Combined { "" } else { layer.name() })?));
        }
    }
    let colour: Vec<(Layer, &radray_image::Image)> = images.iter().map(|(l, i)| (*l, i)).collect();
    crate::render::write_previews(output, &colour, exposure, &mut |p: &Path| {
        written.push((p.to_path_buf(), radray_image::Pending::new(p)));
        Ok(())
    })
}

/// Every band of `output` beside it: all N of one split, or an error naming what is missing.
fn bands_beside(output: &Path) -> Result<Vec<PathBuf>> {
    let found = farm::find_bands(output)?;
    let Some(&(_, n, _)) = found.first() else {
        bail!("no bands of {} found beside it ({}): render them with --tile I/N, or name the band files", output.display(), farm::band_path(output, 0, 1).display().to_string().replace("tile-0-of-1", "tile-I-of-N"));
    };
    if let Some((_, m, p)) = found.iter().find(|(_, m, _)| *m != n) {
        bail!("bands of two splits of {} lie beside it, into {n} and into {m} ({}): remove the stale ones or name the band files", output.display(), p.display());
    }
    let missing: Vec<String> = (0..n).filter(|i| !found.iter().any(|(j, _, _)| j == i)).map(|i| farm::band_path(output, i, n).display().to_string()).collect();
    if !missing.is_empty() {
        bail!("{} of the {n} bands of {} are missing: {}", missing.len(), output.display(), missing.join(", "));
    }
    Ok(found.into_iter().map(|(_, _, p)| p).collect())
}
