//! Camera animation from glTF: the camera follows its node's animated world transform, its
//! ancestors' channels included. Translation, rotation and scale channels are read with the
//! three interpolations glTF has (step, linear with slerp for rotations, cubic spline); channels
//! on every other node are warned about and left in their rest pose (`SCENES.md`).

use glam::{Mat4, Quat, Vec3};

use crate::accessor::read_floats;
use crate::{Camera, Error, ErrorKind};

/// How a track moves between its keys (glTF's `interpolation`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    Step,
    Linear,
    CubicSpline,
}

/// The keys of one channel: for a cubic spline, three values a key (in-tangent, value,
/// out-tangent), as glTF stores them.
#[derive(Clone, Debug)]
struct Track<T> {
    interpolation: Interpolation,
    times: Vec<f32>,
    values: Vec<T>,
}

/// What a track's values are: vectors, and rotations kept unit length.
trait Keyed: Copy {
    fn lerp_to(self, other: Self, s: f32) -> Self;
    fn hermite(v0: Self, b0: Self, v1: Self, a1: Self, s: f32, dt: f32) -> Self;
}

impl Keyed for Vec3 {
    fn lerp_to(self, other: Vec3, s: f32) -> Vec3 {
        self.lerp(other, s)
    }
    fn hermite(v0: Vec3, b0: Vec3, v1: Vec3, a1: Vec3, s: f32, dt: f32) -> Vec3 {
        let [h00, h10, h01, h11] = hermite_basis(s);
        v0 * h00 + b0 * (dt * h10) + v1 * h01 + a1 * (dt * h11)
    }
}

impl Keyed for Quat {
    fn lerp_to(self, other: Quat, s: f32) -> Quat {
        // The shorter way round, as glTF's viewers turn.
        let other = if self.dot(other) < 0.0 { -other } else { other };
        self.slerp(other, s).normalize()
    }
    fn hermite(v0: Quat, b0: Quat, v1: Quat, a1: Quat, s: f32, dt: f32) -> Quat {
        let [h00, h10, h01, h11] = hermite_basis(s);
        let q = Quat::from_vec4(glam::Vec4::from(v0) * h00 + glam::Vec4::from(b0) * (dt * h10) + glam::Vec4::from(v1) * h01 + glam::Vec4::from(a1) * (dt * h11));
        if q.length_squared() > 0.0 {
            q.normalize()
        } else {
            v0
        }
    }
}

/// The cubic Hermite basis at `s` in [0, 1]: the weights of v0, the out-tangent, v1 and the
/// in-tangent (glTF's appendix C).
fn hermite_basis(s: f32) -> [f32; 4] {
    let (s2, s3) = (s * s, s * s * s);
    [2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s, -2.0 * s3 + 3.0 * s2, s3 - s2]
}

impl<T: Keyed> Track<T> {
    /// The value at `time`: the first key's before the track starts, the last key's after it
    /// ends.
    fn at(&self, time: f32) -> T {
        let keys = self.times.len();
        let value = |k: usize| if self.interpolation == Interpolation::CubicSpline { self.values[3 * k + 1] } else { self.values[k] };
        if keys == 1 || time <= self.times[0] {
            return value(0);
        }
        if time >= self.times[keys - 1] {
            return value(keys - 1);
        }
        // The key at or before `time` (times strictly increase).
        let k = self.times.partition_point(|&t| t <= time) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let dt = t1 - t0;
        let s = ((time - t0) / dt).clamp(0.0, 1.0);
        match self.interpolation {
            Interpolation::Step => value(k),
            Interpolation::Linear => value(k).lerp_to(value(k + 1), s),
            Interpolation::CubicSpline => T::hermite(self.values[3 * k + 1], self.values[3 * k + 2], self.values[3 * (k + 1) + 1], self.values[3 * (k + 1)], s, dt),
        }
    }
}

/// One node on the way from the root to the camera: its rest pose and the channels that move
/// it.
#[derive(Clone, Debug)]
struct NodeMotion {
    translation: Vec3,
    rotation: Quat,
    scale: Vec3,
    moves: [Option<Track<Vec3>>; 2],
    turns: Option<Track<Quat>>,
}

impl NodeMotion {
    fn local_at(&self, time: f32) -> Mat4 {
        let t = self.moves[0].as_ref().map_or(self.translation, |k| k.at(time));
        let s = self.moves[1].as_ref().map_or(self.scale, |k| k.at(time));
        let r = self.turns.as_ref().map_or(self.rotation, |k| k.at(time));
        Mat4::from_scale_rotation_translation(s, r, t)
    }
}

/// How a camera moves: its node chain (root first) and the time range of the animation that
/// moves it, in seconds.
#[derive(Clone, Debug)]
pub struct CameraAnimation {
    /// The animation's name (or `animations[i]`).
    pub name: String,
    pub start: f32,
    pub end: f32,
    chain: Vec<NodeMotion>,
}

impl CameraAnimation {
    /// The last frame of the animation at `fps` frames a second, frame k being at `start + k
    /// / fps` (a frame a hair past the end, from rounding, still counts).
    pub fn last_frame(&self, fps: f64) -> usize {
        ((self.end - self.start) as f64 * fps + 1e-6).floor() as usize
    }

    /// The camera node's world transform at `time` (seconds; clamped to the keys at either end).
    pub fn world_at(&self, time: f32) -> Mat4 {
        self.chain.iter().fold(Mat4::IDENTITY, |world, node| world * node.local_at(time))
    }
}

impl Camera {
    /// This camera posed at `time` of its animation (the rest pose if it has none).
    pub fn at(&self, time: f32) -> Camera {
        match &self.animation {
            Some(a) => {
                let mut posed = Camera::from_world(self.name.clone(), a.world_at(time), self.yfov, self.aspect_ratio);
                posed.animation = self.animation.clone();
                posed
            }
            None => self.clone(),
        }
    }
}

/// Gives each camera (`cameras[i]` placed by node `camera_nodes[i]`) the animation that moves
/// its node or an ancestor: the first such animation in the file. Warns once for each animation
/// that moves other nodes (they stay in their rest pose), and where a second animation also
/// moves a camera. `parents[n]` is node n's parent.
pub(crate) fn attach(doc: &gltf::Document, buffers: &[gltf::buffer::Data], cameras: &mut [Camera], camera_nodes: &[usize], parents: &[Option<usize>], source: &str, warnings: &mut Vec<String>) -> Result<(), Error> {
    if doc.animations().next().is_none() {
        return Ok(());
    }
    let chains: Vec<Vec<usize>> = camera_nodes
        .iter()
        .map(|&n| {
            let mut chain = vec![n];
            while let Some(p) = parents[*chain.last().unwrap()] {
                if chain.len() > 256 || chain.contains(&p) {
                    break;
                }
                chain.push(p);
            }
            chain.reverse();
            chain
        })
        .collect();
    let on_camera = |node: usize| chains.iter().any(|c| c.contains(&node));
    let mut taken: Vec<Option<usize>> = vec![None; cameras.len()];
    for anim in doc.animations() {
        let what = match anim.name() {
            Some(n) => format!("animations[{}] '{n}'", anim.index()),
            None => format!("animations[{}]", anim.index()),
        };
        let mut others: Vec<String> = Vec::new();
        for ch in anim.channels() {
            let node = ch.target().node();
            let path = ch.target().property();
            let camera_path = matches!(path, gltf::animation::Property::Translation | gltf::animation::Property::Rotation | gltf::animation::Property::Scale);
            if !(on_camera(node.index()) && camera_path) {
                let name = node.name().map_or(format!("nodes[{}]", node.index()), |n| format!("'{n}'"));
                if !others.contains(&name) {
                    others.push(name);
                }
            }
        }
        if !others.is_empty() {
            let shown = others.iter().take(6).cloned().collect::<Vec<_>>().join(", ");
            let more = if others.len() > 6 { format!(" and {} more", others.len() - 6) } else { String::new() };
            warnings.push(format!("{what} moves nodes other than a camera ({shown}{more}): they are rendered in their rest pose"));
        }
        for (c, chain) in chains.iter().enumerate() {
            let moves_camera = anim.channels().any(|ch| chain.contains(&ch.target().node().index()) && !matches!(ch.target().property(), gltf::animation::Property::MorphTargetWeights));
            if !moves_camera {
                continue;
            }
            if let Some(first) = taken[c] {
                warnings.push(format!("{what} also moves camera '{}', which follows animations[{first}] only", cameras[c].name));
                continue;
            }
            taken[c] = Some(anim.index());
            cameras[c].animation = Some(std::sync::Arc::new(read_camera_animation(doc, &anim, chain, buffers, &format!("{source}: {what}"))?));
        }
    }
    Ok(())
}

fn read_camera_animation(doc: &gltf::Document, anim: &gltf::Animation, chain: &[usize], buffers: &[gltf::buffer::Data], what: &str) -> Result<CameraAnimation, Error> {
    // Every sampler's key times, read once: they give the animation's range, and the
    // camera's channels take theirs from here.
    let key_times: Vec<Vec<f32>> = anim.samplers().map(|sampler| read_times(&sampler.input(), buffers, &format!("{what}.samplers[{}].input", sampler.index()))).collect::<Result<_, _>>()?;
    let start = key_times.iter().map(|t| t[0]).fold(f32::INFINITY, f32::min);
    let end = key_times.iter().map(|t| t[t.len() - 1]).fold(f32::NEG_INFINITY, f32::max);
    let mut motions = Vec::with_capacity(chain.len());
    for &n in chain {
        let node = doc.nodes().nth(n).expect("the chain's nodes are the document's");
        let (t, r, s) = node.transform().decomposed();
        let mut motion = NodeMotion { translation: Vec3::from(t), rotation: Quat::from_array(r).normalize(), scale: Vec3::from(s), moves: [None, None], turns: None };
        for (c, ch) in anim.channels().enumerate().filter(|(_, ch)| ch.target().node().index() == n) {
            let sampler = ch.sampler();
            let at = format!("{what}.channels[{c}] (samplers[{}])", sampler.index());
            let bad = |msg: String| Error::new(ErrorKind::Invalid, at.clone(), msg);
            let interpolation = match sampler.interpolation() {
                gltf::animation::Interpolation::Step => Interpolation::Step,
                gltf::animation::Interpolation::Linear => Interpolation::Linear,
                gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
            };
            let times = key_times[sampler.index()].clone();
            let per_key = if interpolation == Interpolation::CubicSpline { 3 } else { 1 };
            let output = sampler.output();
            if output.count() != per_key * times.len() {
                return Err(bad(format!("its output has {} values for {} keys; {} interpolation needs {}", output.count(), times.len(), format!("{interpolation:?}").to_lowercase(), per_key * times.len())));
            }
            match ch.target().property() {
                gltf::animation::Property::Translation | gltf::animation::Property::Scale => {
                    let values: Vec<Vec3> = read_floats::<3>(&output, buffers, &format!("{at}.output"))?.into_iter().map(Vec3::from).collect();
                    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
                        return Err(bad(format!("output value {k} is not finite")));
                    }
                    let slot = if ch.target().property() == gltf::animation::Property::Translation { 0 } else { 1 };
                    motion.moves[slot] = Some(Track { interpolation, times, values });
                }
                gltf::animation::Property::Rotation => {
                    let values: Vec<Quat> = read_floats::<4>(&output, buffers, &format!("{at}.output"))?.into_iter().map(Quat::from_array).collect();
                    if let Some(k) = values.iter().position(|q| !q.is_finite()) {
                        return Err(bad(format!("output value {k} is not finite")));
                    }
                    // Keys are unit quaternions (tangents are not).
                    let key_values = values.iter().enumerate().filter(|(i, _)| per_key == 1 || i % 3 == 1);
                    if let Some((k, _)) = key_values.clone().find(|(_, q)| q.length_squared() < 1e-12) {
                        return Err(bad(format!("output rotation {k} is zero, not a unit quaternion")));
                    }
                    let values = values.iter().enumerate().map(|(i, q)| if per_key == 1 || i % 3 == 1 { q.normalize() } else { *q }).collect();
                    motion.turns = Some(Track { interpolation, times, values });
                }
                gltf::animation::Property::MorphTargetWeights => {}
            }
        }
        motions.push(motion);
    }
    let name = anim.name().map_or(format!("animations[{}]", anim.index()), str::to_string);
    Ok(CameraAnimation { name, start, end, chain: motions })
}

/// A sampler's key times: finite, at least one, strictly increasing.
fn read_times(acc: &gltf::Accessor, buffers: &[gltf::buffer::Data], what: &str) -> Result<Vec<f32>, Error> {
    let bad = |msg: String| Error::new(ErrorKind::Invalid, what, msg);
    if acc.data_type() != gltf::accessor::DataType::F32 {
        return Err(bad(format!("key times must be floats, not {:?}", acc.data_type())));
    }
    let times: Vec<f32> = read_floats::<1>(acc, buffers, what)?.into_iter().map(|[t]| t).collect();
    if times.is_empty() {
        return Err(bad("has no keys".into()));
    }
    if let Some(k) = times.iter().position(|t| !t.is_finite()) {
        return Err(bad(format!("key time {k} is not finite ({})", times[k])));
    }
    if let Some(k) = times.windows(2).position(|w| w[1] <= w[0]) {
        return Err(bad(format!("key times must increase: key {} at {} s follows {} s", k + 1, times[k + 1], times[k])));
    }
    Ok(times)
}
