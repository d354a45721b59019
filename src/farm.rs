//! Rendering on a farm: which frames and which band of a frame a task renders (`--frames`,
//! `--frame`, `--tile`, the batch system's array index), and the names they are written to.

use std::path::{Path, PathBuf};
use std::str::FromStr;

use anyhow::{bail, Result};

/// Frames a second of a walk-through where `--fps` is not given.
pub const DEFAULT_FPS: f64 = 24.0;

/// An index given, or taken from the batch system's array index (`auto`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Index {
    Given(usize),
    Auto,
}

impl std::fmt::Display for Index {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Index::Given(i) => write!(f, "{i}"),
            Index::Auto => f.write_str("auto"),
        }
    }
}

impl FromStr for Index {
    type Err = String;
    fn from_str(s: &str) -> Result<Index, String> {
        if s.trim() == "auto" {
            return Ok(Index::Auto);
        }
        s.trim().parse().map(Index::Given).map_err(|_| format!("'{s}' is neither a whole number nor auto"))
    }
}

/// `--tile I/N`: band I (from 0) of N.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileSpec {
    pub index: Index,
    pub count: usize,
}

impl FromStr for TileSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<TileSpec, String> {
        let (i, n) = s.split_once('/').ok_or_else(|| format!("'{s}' is not I/N (band I, from 0, of N; or auto/N)"))?;
        let count: usize = n.trim().parse().map_err(|_| format!("'{s}': N must be a whole number of bands"))?;
        if count == 0 {
            return Err(format!("'{s}': there must be at least one band"));
        }
        let index: Index = i.parse()?;
        if let Index::Given(i) = index {
            if i >= count {
                return Err(format!("'{s}': band {i} is out of range; bands are numbered 0 to {}", count - 1));
            }
        }
        Ok(TileSpec { index, count })
    }
}

/// `--frames A..B`: frames A to B, both included (or one frame, `A`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameRange {
    pub first: usize,
    pub last: usize,
}

impl FrameRange {
    pub fn len(&self) -> usize {
        self.last - self.first + 1
    }
}

impl FromStr for FrameRange {
    type Err = String;
    fn from_str(s: &str) -> Result<FrameRange, String> {
        let number = |t: &str| t.trim().parse::<usize>().map_err(|_| format!("'{s}' is not a frame range A..B (whole numbers from 0, both included)"));
        let (first, last) = match s.split_once("..") {
            Some((a, b)) => (number(a)?, number(b.strip_prefix('=').unwrap_or(b))?),
            None => (number(s)?, number(s)?),
        };
        if last < first {
            return Err(format!("'{s}': the range ends before it starts"));
        }
        Ok(FrameRange { first, last })
    }
}

/// The array index of this task: `SLURM_ARRAY_TASK_ID` minus `SLURM_ARRAY_TASK_MIN`, or
/// Kubernetes' `JOB_COMPLETION_INDEX`, or `AWS_BATCH_JOB_ARRAY_INDEX`; checked to be below
/// `count`, the number of tasks the work needs, and where Slurm says how many tasks its array
/// has (`SLURM_ARRAY_TASK_COUNT`), that it is `count`. `what` names the work in messages.
pub fn array_index(count: usize, what: &str) -> Result<(usize, String)> {
    array_index_from(&|k| std::env::var(k).ok(), count, what)
}

fn array_index_from(var: &dyn Fn(&str) -> Option<String>, count: usize, what: &str) -> Result<(usize, String)> {
    let number = |k: &str| -> Result<Option<usize>> {
        match var(k) {
            None => Ok(None),
            Some(v) => match v.trim().parse::<usize>() {
                Ok(n) => Ok(Some(n)),
                Err(_) => bail!("{k}={v} is not a whole number"),
            },
        }
    };
    let (index, from) = if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
        let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        if id < min {
            bail!("SLURM_ARRAY_TASK_ID={id} is below SLURM_ARRAY_TASK_MIN={min}");
        }
        if let Some(tasks) = number("SLURM_ARRAY_TASK_COUNT")? {
            if tasks != count {
                bail!("the Slurm array has {tasks} tasks (SLURM_ARRAY_TASK_COUNT) but {what} needs {count}: submit it with --array=0-{}", count - 1);
            }
        }
        (id - min, format!("SLURM_ARRAY_TASK_ID={id} minus SLURM_ARRAY_TASK_MIN={min}"))
    } else if let Some(i) = number("JOB_COMPLETION_INDEX")? {
        (i, format!("JOB_COMPLETION_INDEX={i}"))
    } else if let Some(i) = number("AWS_BATCH_JOB_ARRAY_INDEX")? {
        (i, format!("AWS_BATCH_JOB_ARRAY_INDEX={i}"))
    } else {
        bail!("auto takes the index from a batch system's array task, but none of SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX and AWS_BATCH_JOB_ARRAY_INDEX is set; give the number instead");
    };
    if index >= count {
        bail!("the array index {index} ({from}) is out of range: {what} has {count} (0 to {})", count - 1);
    }
    Ok((index, from))
}

/// Worker threads from `SLURM_CPUS_PER_TASK`, where Slurm sets it.
pub fn slurm_threads() -> Option<usize> {
    std::env::var("SLURM_CPUS_PER_TASK").ok()?.trim().parse().ok().filter(|&n: &usize| n > 0)
}

/// Rows `y0..y1` of band `i` of `n` of an image `height` rows high (as equal as whole rows
/// make them).
pub fn band_rows(i: usize, n: usize, height: usize) -> std::ops::Range<usize> {
    (i * height / n)..((i + 1) * height / n)
}

/// An output name with a frame placeholder: a run of `#` in its file name, replaced by the
/// frame number padded with zeros to its length (`walk.####.exr`).
#[derive(Clone, Debug)]
pub struct Pattern {
    path: PathBuf,
    /// The file name around the run of `#`, and the run's length.
    run: Option<(String, usize, String)>,
}

impl Pattern {
    pub fn new(path: &Path) -> Result<Pattern> {
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if path.parent().is_some_and(|p| p.to_string_lossy().contains('#')) {
            bail!("output {}: the frame placeholder (a run of #) must be in the file name, not in the folder", path.display());
        }
        let run = match name.find('#') {
            None => None,
            Some(start) => {
                let len = name[start..].find(|c| c != '#').unwrap_or(name.len() - start);
                let after = &name[start + len..];
                if after.contains('#') {
                    bail!("output {}: one frame placeholder (a run of #) at most", path.display());
                }
                Some((name[..start].to_string(), len, after.to_string()))
            }
        };
        Ok(Pattern { path: path.to_path_buf(), run })
    }

    pub fn has_placeholder(&self) -> bool {
        self.run.is_some()
    }

    /// The name of frame `frame` (the pattern itself if it has no placeholder).
    pub fn frame(&self, frame: usize) -> PathBuf {
        match &self.run {
            None => self.path.clone(),
            Some((before, len, after)) => self.path.with_file_name(format!("{before}{frame:0len$}{after}")),
        }
    }

    /// The pattern for ffmpeg: the run as `%0Nd`, `%` escaped.
    pub fn printf(&self) -> PathBuf {
        let escape = |s: &str| s.replace('%', "%%");
        match &self.run {
            None => self.path.with_file_name(escape(&self.path.file_name().unwrap_or_default().to_string_lossy())),
            Some((before, len, after)) => self.path.with_file_name(format!("{}%0{len}d{}", escape(before), escape(after))),
        }
    }

    /// The walk-through's video beside its frames: the name without the placeholder (and the
    /// `.`, `_` or `-` before it), as `.mp4`.
    pub fn video(&self) -> PathBuf {
        let name = match &self.run {
            Some((before, _, after)) => format!("{}{after}", before.trim_end_matches(['.', '_', '-'])),
            None => self.path.file_name().unwrap_or_default().to_string_lossy().into_owned(),
        };
        let stem = Path::new(&name).file_stem().map_or(String::new(), |s| s.to_string_lossy().into_owned());
        self.path.with_file_name(format!("{}.mp4", if stem.is_empty() { "walk" } else { &stem }))
    }
}

/// The file band `i` of `n` of `output` is written to: `NAME.tile-I-of-N.exr`.
pub fn band_path(output: &Path, i: usize, n: usize) -> PathBuf {
    let stem = output.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = output.extension().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "exr".into());
    output.with_file_name(format!("{stem}.tile-{i}-of-{n}.{ext}"))
}

/// The bands of `output` that exist beside it, as `(i, n, path)`, in order.
pub fn find_bands(output: &Path) -> Result<Vec<(usize, usize, PathBuf)>> {
    let dir = output.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let stem = output.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = output.extension().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "exr".into());
    let prefix = format!("{stem}.tile-");
    let suffix = format!(".{ext}");
    let mut found = Vec::new();
    let entries = std::fs::read_dir(dir).map_err(|e| anyhow::anyhow!("cannot list {}: {e}", dir.display()))?;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(middle) = name.strip_prefix(&prefix).and_then(|r| r.strip_suffix(&suffix)) else { continue };
        let Some((i, n)) = middle.split_once("-of-") else { continue };
        if let (Ok(i), Ok(n)) = (i.parse::<usize>(), n.parse::<usize>()) {
            found.push((i, n, output.with_file_name(&name)));
        }
    }
    found.sort();
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(pairs: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| pairs.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
    }

    #[test]
    fn the_array_index_is_counted_from_the_arrays_first_task() {
        let slurm = [("SLURM_ARRAY_TASK_ID", "7"), ("SLURM_ARRAY_TASK_MIN", "5"), ("SLURM_ARRAY_TASK_COUNT", "4")];
        assert_eq!(array_index_from(&env(&slurm), 4, "the frame").unwrap().0, 2);
        // Slurm's count must be the work's.
        let e = array_index_from(&env(&slurm), 3, "--tile auto/3").unwrap_err().to_string();
        assert!(e.contains("4 tasks") && e.contains("--array=0-2"), "{e}");
        let past = [("SLURM_ARRAY_TASK_ID", "9"), ("SLURM_ARRAY_TASK_MIN", "5")];
        assert!(array_index_from(&env(&past), 4, "x").unwrap_err().to_string().contains("out of range"));
        assert_eq!(array_index_from(&env(&[("JOB_COMPLETION_INDEX", "3")]), 4, "x").unwrap().0, 3);
        assert_eq!(array_index_from(&env(&[("AWS_BATCH_JOB_ARRAY_INDEX", "0")]), 4, "x").unwrap().0, 0);
        assert!(array_index_from(&env(&[("JOB_COMPLETION_INDEX", "x1")]), 4, "x").unwrap_err().to_string().contains("not a whole number"));
        assert!(array_index_from(&env(&[]), 4, "x").unwrap_err().to_string().contains("none of SLURM_ARRAY_TASK_ID"));
    }

    #[test]
    fn bands_cover_every_row_once() {
        for (n, h) in [(1, 1), (4, 64), (3, 100), (7, 7), (5, 3)] {
            let mut next = 0;
            for i in 0..n {
                let r = band_rows(i, n, h);
                assert_eq!(r.start, next);
                next = r.end;
            }
            assert_eq!(next, h);
        }
    }

    #[test]
    fn patterns_name_frames_and_the_video() {
        let p = Pattern::new(Path::new("out/walk.####.exr")).unwrap();
        assert_eq!(p.frame(7), Path::new("out/walk.0007.exr"));
        assert_eq!(p.frame(12345), Path::new("out/walk.12345.exr"));
        assert_eq!(p.printf(), Path::new("out/walk.%04d.exr"));
        assert_eq!(p.video(), Path::new("out/walk.mp4"));
        assert!(!Pattern::new(Path::new("a.exr")).unwrap().has_placeholder());
        assert!(Pattern::new(Path::new("a##b##.exr")).is_err());
        assert!(Pattern::new(Path::new("f###/a.exr")).is_err());
        assert_eq!(band_path(Path::new("o/f.0003.exr"), 2, 4), Path::new("o/f.0003.tile-2-of-4.exr"));
    }

    #[test]
    fn specs_parse_and_refuse_what_is_out_of_range() {
        assert_eq!("2/4".parse::<TileSpec>().unwrap(), TileSpec { index: Index::Given(2), count: 4 });
        assert_eq!("auto/4".parse::<TileSpec>().unwrap().index, Index::Auto);
        assert!("4/4".parse::<TileSpec>().unwrap_err().contains("out of range"));
        assert!("1/0".parse::<TileSpec>().is_err());
        assert!("2".parse::<TileSpec>().is_err());
        assert_eq!("3..9".parse::<FrameRange>().unwrap(), FrameRange { first: 3, last: 9 });
        assert_eq!("5".parse::<FrameRange>().unwrap().len(), 1);
        assert!("9..3".parse::<FrameRange>().is_err());
    }
}
