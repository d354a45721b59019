//! Saved solutions and solver checkpoints: a small versioned binary format.
//!
//! A file holds what rebuilds a [`crate::RadiositySolution`] for the scene it was made from: the
//! scene's fingerprint, the mesh sizes and the ordered element splits of adaptive subdivision
//! (the mesh is rebuilt deterministically from these), and each leaf's radiosity and
//! irradiance. A checkpoint also holds the solver's state, so that a resumed solve continues
//! exactly where it stopped: form factors are recomputed (they are seeded from element and patch
//! indices, so they come out identical) and the final result equals an uninterrupted run's.
//! This module encodes and decodes bytes; the caller reads and writes files.
//!
//! Layout (little-endian): magic `RADRAY\0S`, version u32, kind u8 (0 solution, 1 checkpoint),
//! scene fingerprint u64, settings fingerprint u64, patch size f64, element size f64, split
//! count u32 and splits u32..., the strategy u8 (0 patch and element, 1 the hierarchy), leaf
//! count u32 and per leaf radiosity, irradiance and direct irradiance as 9 f64; a checkpoint
//! adds round u32, sweeps done u64, the stopping rule's state (the last change and two ratios of
//! successive changes, 3 f64, -1 for none), an unshot flag u8 with, if set, 3 f64 per patch count u32
//! entries, then the hierarchy's links (count u32, each receiver u32, source u32, factor,
//! unoccluded factor, visibility and spread f32, then the 8 bytes of its visible shares over
//! the source's grandchildren; none for patch and element; the hidden pairs as links of factor
//! zero) and its threshold scale f64. Every file (the
//! form-factor cache too) ends in the CRC-32C of all the bytes before it, u32: any damaged byte
//! is refused before anything is read ([`seal`], [`unseal`]).

use glam::DVec3;
use radray_scene::Scene;

use crate::strategy::History;
use crate::{Error, Settings};

const MAGIC: &[u8; 8] = b"RADRAY\0S";
/// The format version; files of another version are refused.
pub const VERSION: u32 = 6;

/// What a file holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Saved {
    pub checkpoint: Option<SolverState>,
    pub scene_fingerprint: u64,
    pub settings_fingerprint: u64,
    pub patch_size: f64,
    pub element_size: f64,
    /// Elements split by adaptive subdivision, in order.
    pub splits: Vec<u32>,
    /// The strategy that solved ("patch-element" or "hierarchy").
    pub strategy: String,
    /// Per leaf (in leaf order): radiosity, irradiance and its share straight from the emitters.
    pub radiosity: Vec<DVec3>,
    pub irradiance: Vec<DVec3>,
    pub direct: Vec<DVec3>,
}

/// The strategies' codes in the file.
const STRATEGIES: [&str; 2] = ["patch-element", "hierarchy"];

/// Where an interrupted solve stood.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverState {
    /// Refinement round (0 = the first solve).
    pub round: u32,
    /// Sweeps (or shots) done in this round.
    pub iterations: u64,
    /// The stopping rule's memory of them ([`crate::solve::ConvergenceState`]).
    pub convergence: crate::solve::ConvergenceState,
    /// Progressive refinement's unshot radiosity per patch.
    pub unshot: Option<Vec<DVec3>>,
    /// The hierarchy's links of the round under way, and its threshold's scale.
    pub links: Vec<crate::hierarchy::Link>,
    pub threshold_scale: f64,
}

/// Where a resumed solve starts: a checkpoint's radiosity per leaf, progressive refinement's
/// unshot radiosity per patch and the sweeps done; all empty for a fresh start.
#[derive(Clone, Debug, Default)]
pub struct Resume {
    pub radiosity: Option<Vec<DVec3>>,
    pub unshot: Option<Vec<DVec3>>,
    pub iterations: usize,
    pub convergence: Option<crate::solve::ConvergenceState>,
}

impl Saved {
    /// The checkpoint of a solve: its refinement `history`, the solver's state and per-leaf
    /// radiosity `b`, tied to the scene and settings by their fingerprints.
    #[allow(clippy::too_many_arguments)] // what a checkpoint holds, each named
    pub fn checkpoint(history: &History, (iterations, convergence): (usize, crate::solve::ConvergenceState), unshot: Option<&[DVec3]>, b: &[DVec3], scene_fingerprint: u64, settings_fingerprint: u64, sizes: crate::mesh::MeshSizes, strategy: &str) -> Saved {
        Saved {
            checkpoint: Some(SolverState { round: history.round, iterations: iterations as u64, convergence, unshot: unshot.map(<[DVec3]>::to_vec), links: history.links.clone(), threshold_scale: history.threshold_scale }),
            scene_fingerprint,
            settings_fingerprint,
            patch_size: sizes.patch,
            element_size: sizes.element,
            splits: history.splits.clone(),
            strategy: strategy.into(),
            radiosity: b.to_vec(),
            irradiance: vec![DVec3::ZERO; b.len()],
            direct: vec![DVec3::ZERO; b.len()],
        }
    }

    /// The refinement history to replay, if this file is a checkpoint of this scene made with
    /// these settings.
    pub fn check_resumable(&self, scene_fingerprint: u64, settings_fingerprint: u64, strategy: &str) -> Result<History, Error> {
        let Some(state) = &self.checkpoint else {
            return Err(Error::BadFile("this is a saved solution, not a checkpoint".into()));
        };
        if self.scene_fingerprint != scene_fingerprint {
            return Err(Error::BadFile("the checkpoint was made for a different scene".into()));
        }
        if self.strategy != strategy {
            let name = |s: &str| if s == "hierarchy" { "the hierarchy (--hierarchy on)" } else { "patch and element (--hierarchy off)" };
            return Err(Error::BadFile(format!("the checkpoint was made by {}, and this run solves by {}; resume with the same --hierarchy", name(&self.strategy), name(strategy))));
        }
        if self.settings_fingerprint != settings_fingerprint {
            return Err(Error::BadFile("the checkpoint was made with different settings; resume with the same options".into()));
        }
        Ok(History { splits: self.splits.clone(), round: state.round, links: state.links.clone(), threshold_scale: state.threshold_scale })
    }

    /// The solver's start, once the history is replayed onto `leaves` leaves over `patches`
    /// patches: every count checked against them.
    pub fn into_resume(self, leaves: usize, patches: usize) -> Result<Resume, Error> {
        let state = self.checkpoint.ok_or_else(|| Error::BadFile("this is a saved solution, not a checkpoint".into()))?;
        if self.radiosity.len() != leaves {
            return Err(Error::BadFile(format!("the checkpoint holds {} elements but the mesh has {}", self.radiosity.len(), leaves)));
        }
        if state.unshot.as_ref().is_some_and(|u| u.len() != patches) {
            return Err(Error::BadFile("the checkpoint's progressive state does not match the mesh".into()));
        }
        Ok(Resume { radiosity: Some(self.radiosity), unshot: state.unshot, iterations: state.iterations as usize, convergence: Some(state.convergence) })
    }
}

/// FNV-1a, 64 bits: a stable fingerprint (not a cryptographic one).
struct Fnv(u64);
impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 = (self.0 ^ x as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn f32(&mut self, v: f32) {
        self.bytes(&v.to_bits().to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.bytes(&v.to_bits().to_le_bytes());
    }
}

/// A fingerprint of everything in a scene that pass one reads: geometry, surfaces, materials,
/// textures and punctual lights (not the cameras: a solution serves every view).
pub fn scene_fingerprint(scene: &Scene) -> u64 {
    let mut h = Fnv::new();
    for t in &scene.triangles {
        for p in t.positions {
            p.to_array().iter().for_each(|c| h.f32(*c));
        }
        h.bytes(&t.surface.to_le_bytes());
    }
    for s in &scene.surfaces {
        h.bytes(&s.material.to_le_bytes());
    }
    for m in &scene.materials {
        h.bytes(format!("{:?}", m.kind).as_bytes());
        m.base_color.to_array().iter().chain(m.emission.to_array().iter()).for_each(|c| h.f32(*c));
        h.bytes(&[m.double_sided as u8, m.base_color_texture.is_some() as u8]);
    }
    // Every texel: an element's reflectance and emission are its texture's mean over it.
    for t in &scene.textures {
        t.texels.iter().for_each(|c| c.to_array().iter().for_each(|x| h.f32(*x)));
    }
    // Punctual lights light pass one too: a solution of other lights is another solution.
    for l in &scene.lights {
        h.bytes(format!("{:?}", l).as_bytes());
    }
    h.0
}

/// A fingerprint of the settings a resumed solve must share with the interrupted one.
pub fn settings_fingerprint(s: &Settings) -> u64 {
    // The memory budget is left out: its default follows the memory free at the start, and a
    // resume saves the links it allowed.
    let s = s.reproducible();
    let mut h = Fnv::new();
    h.bytes(format!("{:?}", s).as_bytes());
    h.f64(0.0);
    h.0
}

/// Encodes a saved solution or checkpoint.
pub fn encode(saved: &Saved) -> Vec<u8> {
    let mut out = Vec::with_capacity(64 + saved.splits.len() * 4 + saved.radiosity.len() * 48);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.push(saved.checkpoint.is_some() as u8);
    out.extend_from_slice(&saved.scene_fingerprint.to_le_bytes());
    out.extend_from_slice(&saved.settings_fingerprint.to_le_bytes());
    out.extend_from_slice(&saved.patch_size.to_le_bytes());
    out.extend_from_slice(&saved.element_size.to_le_bytes());
    out.extend_from_slice(&(saved.splits.len() as u32).to_le_bytes());
    saved.splits.iter().for_each(|s| out.extend_from_slice(&s.to_le_bytes()));
    out.push(STRATEGIES.iter().position(|&s| s == saved.strategy).unwrap_or(0) as u8);
    out.extend_from_slice(&(saved.radiosity.len() as u32).to_le_bytes());
    for ((b, h), d) in saved.radiosity.iter().zip(&saved.irradiance).zip(&saved.direct) {
        [b, h, d].iter().flat_map(|v| v.to_array()).for_each(|c| out.extend_from_slice(&c.to_le_bytes()));
    }
    if let Some(state) = &saved.checkpoint {
        out.extend_from_slice(&state.round.to_le_bytes());
        out.extend_from_slice(&state.iterations.to_le_bytes());
        state.convergence.iter().for_each(|c| out.extend_from_slice(&c.to_le_bytes()));
        match &state.unshot {
            Some(u) => {
                out.push(1);
                out.extend_from_slice(&(u.len() as u32).to_le_bytes());
                u.iter().for_each(|v| v.to_array().iter().for_each(|c| out.extend_from_slice(&c.to_le_bytes())));
            }
            None => out.push(0),
        }
        out.extend_from_slice(&(state.links.len() as u32).to_le_bytes());
        for l in &state.links {
            for w in [l.receiver, l.source, l.factor.to_bits(), l.open.to_bits(), l.visibility.to_bits(), l.spread.to_bits()] {
                out.extend_from_slice(&w.to_le_bytes());
            }
            out.extend_from_slice(&l.children);
        }
        out.extend_from_slice(&state.threshold_scale.to_le_bytes());
    }
    seal(out)
}

/// Appends the CRC-32C of `bytes` to them: what every file this module writes ends with.
pub fn seal(mut bytes: Vec<u8>) -> Vec<u8> {
    let crc = crc32c::crc32c(&bytes);
    bytes.extend_from_slice(&crc.to_le_bytes());
    bytes
}

/// The contents of a sealed file of this `magic` and version, without its checksum. Refused,
/// in this order: another kind of file (`what` names the kind), another format version
/// (`stale`, whose `{}` is the file's version), a checksum that does not match (a damaged or
/// edited file).
pub fn unseal<'a>(bytes: &'a [u8], magic: &[u8; 8], what: &str, stale: &str) -> Result<&'a [u8], Error> {
    if !bytes.starts_with(magic) {
        return Err(Error::BadFile(format!("not a {what}")));
    }
    if bytes.len() < 16 {
        return Err(Error::BadFile(format!("truncated: {} bytes, too short for a {what}", bytes.len())));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap());
    if version != VERSION {
        return Err(Error::BadFile(format!("{}; this radray reads version {VERSION}", stale.replace("{}", &version.to_string()))));
    }
    let (body, tail) = bytes.split_at(bytes.len() - 4);
    let stored = u32::from_le_bytes(tail.try_into().unwrap());
    let actual = crc32c::crc32c(body);
    if stored != actual {
        return Err(Error::BadFile(format!("damaged or truncated: its CRC-32C is {actual:08x} where the file says {stored:08x} (changed after radray wrote it; solve again)")));
    }
    Ok(body)
}

/// Reads `bytes`, refusing anything that is not a complete file of this version.
pub fn decode(bytes: &[u8]) -> Result<Saved, Error> {
    let bytes = unseal(bytes, MAGIC, "radray solution file", "format version {} (solve the scene again)")?;
    let mut r = Reader { bytes, at: 12 };
    let kind = r.u8()?;
    if kind > 1 {
        return Err(Error::BadFile(format!("unknown kind {kind}")));
    }
    let scene_fingerprint = r.u64()?;
    let settings_fingerprint = r.u64()?;
    let patch_size = r.f64()?;
    let element_size = r.f64()?;
    if !(patch_size > 0.0 && patch_size <= 1.0 && element_size > 0.0 && element_size <= 1.0) {
        return Err(Error::BadFile("mesh sizes out of range".into()));
    }
    let splits = (0..r.count(4)?).map(|_| r.u32()).collect::<Result<Vec<_>, _>>()?;
    let code = r.u8()?;
    let strategy = STRATEGIES.get(code as usize).ok_or_else(|| Error::BadFile(format!("unknown strategy code {code}")))?.to_string();
    let leaves = r.count(72)?;
    let mut radiosity = Vec::with_capacity(leaves);
    let mut irradiance = Vec::with_capacity(leaves);
    let mut direct = Vec::with_capacity(leaves);
    for _ in 0..leaves {
        radiosity.push(r.dvec3()?);
        irradiance.push(r.dvec3()?);
        direct.push(r.dvec3()?);
    }
    let checkpoint = if kind == 1 {
        let round = r.u32()?;
        let iterations = r.u64()?;
        let convergence = [r.f64()?, r.f64()?, r.f64()?];
        let unshot = match r.u8()? {
            0 => None,
            1 => Some((0..r.count(24)?).map(|_| r.dvec3()).collect::<Result<Vec<_>, _>>()?),
            x => return Err(Error::BadFile(format!("bad unshot flag {x}"))),
        };
        let links = (0..r.count(32)?)
            .map(|_| -> Result<crate::hierarchy::Link, Error> {
                let (receiver, source) = (r.u32()?, r.u32()?);
                let (factor, open, visibility, spread) = (f32::from_bits(r.u32()?), f32::from_bits(r.u32()?), f32::from_bits(r.u32()?), f32::from_bits(r.u32()?));
                let mut children = [0u8; 8];
                for c in &mut children {
                    *c = r.u8()?;
                }
                Ok(crate::hierarchy::Link { receiver, source, factor, open, visibility, spread, children })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let threshold_scale = r.f64()?;
        Some(SolverState { round, iterations, convergence, unshot, links, threshold_scale })
    } else {
        None
    };
    if r.at != bytes.len() {
        return Err(Error::BadFile(format!("{} unexpected bytes at the end", bytes.len() - r.at)));
    }
    Ok(Saved { checkpoint, scene_fingerprint, settings_fingerprint, patch_size, element_size, splits, strategy, radiosity, irradiance, direct })
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], Error> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len()).ok_or_else(|| Error::BadFile("truncated".into()))?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, Error> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, Error> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u64(&mut self) -> Result<u64, Error> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn f64(&mut self) -> Result<f64, Error> {
        let v = f64::from_le_bytes(self.take(8)?.try_into().unwrap());
        if v.is_finite() {
            Ok(v)
        } else {
            Err(Error::BadFile("a non-finite number".into()))
        }
    }
    fn dvec3(&mut self) -> Result<DVec3, Error> {
        Ok(DVec3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    /// A count of items of `size` bytes each, refused if the rest of the file cannot hold them
    /// (so a corrupt count never allocates).
    fn count(&mut self, size: usize) -> Result<usize, Error> {
        let n = self.u32()? as usize;
        if n.saturating_mul(size) > self.bytes.len() - self.at {
            return Err(Error::BadFile(format!("a count of {n} is more than the file holds")));
        }
        Ok(n)
    }
}

/// Form factors depend only on geometry: rows kept by element geometry (polygon and lattice
/// rectangle), valid for the geometry and form-factor settings `key` was made from
/// ([`form_factor_key`]). Emission and diffuse reflectance are not in the key, so a re-solve after
/// changing only those reuses every row whose element exists again.
///
/// The hierarchy keeps its links' transfers the same way ([`Transfer`] by node pair and draw,
/// nodes by geometry: a polygon and lattice rectangle, or a cluster's index in the tree built
/// from the geometry), valid for `link_key` ([`link_cache_key`]). A change of lights or colours
/// refines the links differently, so only the pairs decided again are reused.
#[derive(Clone, Debug, Default)]
pub struct FormFactorCache {
    pub key: u64,
    pub rows: std::collections::HashMap<(u32, [u32; 4]), Vec<(u32, f32)>>,
    /// Rows served from the cache, and computed, in the last solve.
    pub hits: usize,
    pub misses: usize,
    pub link_key: u64,
    pub links: std::collections::HashMap<TransferKey, Transfer>,
    /// Transfers served from the cache, and computed, in the last hierarchical solve.
    pub link_hits: usize,
    pub link_misses: usize,
}

/// A node pair by geometry (receiver, then source: polygon and lattice rectangle, or
/// `u32::MAX` and a cluster's index) and the draw of its rays (0: none, 1 + the draw).
pub type TransferKey = ([u32; 10], u8);

/// One estimate of a hierarchy link's transfer (see `hierarchy::links`): the unoccluded factor,
/// the visible one, the share of kernel-weighted rays no opaque surface blocked, the factor's
/// spread over the receiver, and where the visible rays fell on the source (4 bits a bin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transfer {
    pub open: f64,
    pub seen: f64,
    pub clear: f64,
    pub spread: f64,
    pub children: [u8; 8],
}

/// The key of the hierarchy's transfers: the geometry as for [`form_factor_key`] (with the
/// hierarchy's mesh sizes), the visibility rays per link and the seed they are drawn from.
pub fn link_cache_key(scene: &Scene, settings: &Settings) -> u64 {
    let mut h = Fnv(form_factor_key(scene, settings, false));
    h.bytes(format!("{:?}{}", settings.hierarchy.visibility_rays, settings.seed).as_bytes());
    h.0
}

const CACHE_MAGIC: &[u8; 8] = b"RADRAY\0F";

/// The cache key: geometry (positions, which faces receive), mesh sizes and form-factor settings.
pub fn form_factor_key(scene: &Scene, settings: &Settings, renormalize: bool) -> u64 {
    let mut h = Fnv::new();
    for t in &scene.triangles {
        t.positions.iter().for_each(|p| p.to_array().iter().for_each(|c| h.f32(*c)));
        h.bytes(&t.surface.to_le_bytes());
    }
    for s in &scene.surfaces {
        let m = &scene.materials[s.material as usize];
        h.bytes(&[m.two_faced() as u8, m.base_color_texture.is_some() as u8]);
        // Which surfaces are specular, and panes' indices (visibility passes through them).
        h.bytes(format!("{:?}", m.kind).as_bytes());
    }
    h.bytes(format!("{:?}{:?}{renormalize}{}{}", settings.sizes, settings.formfactor, settings.extended.windows, settings.extended.translucency).as_bytes());
    // How visibility is sampled (rows of another scheme are estimates of the same factors, but
    // not the ones this radray computes): receiver points on a Latin square of the source's
    // strata, emitters' patches 4x4 a point. Which surfaces emit is left out, so that a re-solve
    // with other lights reuses the rows (those of a new emitter keep their coarser sampling).
    h.bytes(b"visibility: latin strata, emitters 4x4");
    h.0
}

impl FormFactorCache {
    pub fn new(key: u64) -> Self {
        FormFactorCache { key, ..Default::default() }
    }

    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(CACHE_MAGIC);
        out.extend_from_slice(&VERSION.to_le_bytes());
        out.extend_from_slice(&self.key.to_le_bytes());
        out.extend_from_slice(&(self.rows.len() as u32).to_le_bytes());
        let mut keys: Vec<_> = self.rows.keys().copied().collect();
        keys.sort_unstable();
        for k in keys {
            let row = &self.rows[&k];
            out.extend_from_slice(&k.0.to_le_bytes());
            k.1.iter().for_each(|v| out.extend_from_slice(&v.to_le_bytes()));
            out.extend_from_slice(&(row.len() as u32).to_le_bytes());
            for (j, f) in row {
                out.extend_from_slice(&j.to_le_bytes());
                out.extend_from_slice(&f.to_le_bytes());
            }
        }
        out.extend_from_slice(&self.link_key.to_le_bytes());
        out.extend_from_slice(&(self.links.len() as u32).to_le_bytes());
        let mut keys: Vec<_> = self.links.keys().copied().collect();
        keys.sort_unstable();
        for k in keys {
            let t = &self.links[&k];
            k.0.iter().for_each(|v| out.extend_from_slice(&v.to_le_bytes()));
            out.push(k.1);
            for v in [t.open, t.seen, t.clear, t.spread] {
                out.extend_from_slice(&v.to_le_bytes());
            }
            out.extend_from_slice(&t.children);
        }
        seal(out)
    }

    pub fn decode(bytes: &[u8]) -> Result<FormFactorCache, Error> {
        let bytes = unseal(bytes, CACHE_MAGIC, "radray form-factor cache", "form-factor cache version {}")?;
        let mut r = Reader { bytes, at: 12 };
        let key = r.u64()?;
        let mut rows = std::collections::HashMap::new();
        for _ in 0..r.count(24)? {
            let poly = r.u32()?;
            let rect = [r.u32()?, r.u32()?, r.u32()?, r.u32()?];
            let n = r.count(8)?;
            let mut row = Vec::with_capacity(n);
            for _ in 0..n {
                let j = r.u32()?;
                let f = f32::from_le_bytes(r.take(4)?.try_into().unwrap());
                if !(f.is_finite() && f >= 0.0) {
                    return Err(Error::BadFile("a non-finite or negative form factor".into()));
                }
                row.push((j, f));
            }
            rows.insert((poly, rect), row);
        }
        let link_key = r.u64()?;
        let mut links = std::collections::HashMap::new();
        for _ in 0..r.count(81)? {
            let mut nodes = [0u32; 10];
            for v in &mut nodes {
                *v = r.u32()?;
            }
            let draw = r.u8()?;
            let (open, seen, clear, spread) = (r.f64()?, r.f64()?, r.f64()?, r.f64()?);
            if ![open, seen, clear, spread].iter().all(|v| v.is_finite() && *v >= 0.0) {
                return Err(Error::BadFile("a non-finite or negative link transfer".into()));
            }
            let mut children = [0u8; 8];
            for c in &mut children {
                *c = r.u8()?;
            }
            links.insert((nodes, draw), Transfer { open, seen, clear, spread, children });
        }
        if r.at != bytes.len() {
            return Err(Error::BadFile("unexpected bytes at the end".into()));
        }
        Ok(FormFactorCache { key, rows, hits: 0, misses: 0, link_key, links, link_hits: 0, link_misses: 0 })
    }
}
