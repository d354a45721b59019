//! `radray compare`: two EXR images against each other, as the reference tests judge them.

use anyhow::{bail, Context, Result};

use crate::args::CompareArgs;

pub fn compare(args: CompareArgs) -> Result<()> {
    use radray_image::exr_io::{read_channels, read_layer};
    if args.block == 0 {
        bail!("--block must be at least 1");
    }
    if args.downsample == 0 {
        bail!("--downsample must be at least 1");
    }
    let test = read_layer(&args.test, &args.layer)?.downsample(args.downsample);
    let ref_layer = match &args.reference_layer {
        Some(l) => l.clone(),
        None => {
            let (_, _, channels) = read_channels(&args.reference)?;
            if channels.iter().any(|(n, _)| n == "R") { String::new() } else { args.layer.clone() }
        }
    };
    let reference = read_layer(&args.reference, &ref_layer)?;
    if (test.width, test.height) != (reference.width, reference.height) {
        bail!("{} is {}x{} but {} is {}x{}", args.test.display(), test.width, test.height, args.reference.display(), reference.width, reference.height);
    }
    let c = radray_image::metrics::compare(&test, &reference, args.block, None).map_err(anyhow::Error::msg)?;
    let flip = radray_image::metrics::flip_mean(&test, &reference, 1.0).map_err(anyhow::Error::msg)?;
    out!("compared {} against {} ({}x{}, {}x{} blocks: {})", args.test.display(), args.reference.display(), test.width, test.height, args.block, args.block, c.compared);
    out!("mean ratio (R G B):     {:.4} {:.4} {:.4}", c.mean_ratio.x, c.mean_ratio.y, c.mean_ratio.z);
    out!("RMSE (R G B):           {:.5} {:.5} {:.5}", c.rmse.x, c.rmse.y, c.rmse.z);
    out!("relative RMSE (R G B):  {:.4} {:.4} {:.4}", c.relative_rmse.x, c.relative_rmse.y, c.relative_rmse.z);
    out!("relative RMSE (all):    {:.4}", c.relative_rmse_all);
    out!("max abs error:          {:.5}", c.max_abs_error);
    out!("values off by > 5%:     {:.2}%", c.fraction_over_5_percent * 100.0);
    out!("mean LDR-FLIP:          {flip:.4}");
    out!("pixels differing:       {} of {} (bit for bit)", c.differing_pixels, test.pixels.len());
    if let Some(path) = &args.diff {
        let mean = reference.mean().dot(glam::Vec3::new(0.2126, 0.7152, 0.0722));
        let picture = radray_image::metrics::difference_image(&test, &reference, 0.1 * mean.max(1e-12));
        radray_image::png::write(path, &picture, 1.0).with_context(|| format!("cannot write {}", path.display()))?;
        out!("difference picture:     {}", path.display());
    }
    Ok(())
}
