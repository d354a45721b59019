//! What a material gives at one point of a triangle: the base colour's and the emission's
//! variation (textures and `COLOR_0`), the alpha, and whether the point is cut away. Pass one
//! averages these over its elements; pass two reads them per pixel; the ray queries read
//! [`Cutouts`], so that every ray in both passes goes through the same holes.

use glam::{Vec2, Vec3, Vec4};

use crate::{AlphaMode, Material, Scene, Texture, Triangle};

/// The value at barycentric `b` (weights of vertices 1 and 2) of per-vertex values `v`.
fn at<T: std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T> + Copy>(v: [T; 3], b: Vec2) -> T {
    v[0] * (1.0 - b.x - b.y) + v[1] * b.x + v[2] * b.y
}

/// The alpha of a point: the factor, times the texture's alpha, times the vertex colours'.
fn alpha(base_alpha: f32, texture: Option<&Texture>, uvs: Option<[Vec2; 3]>, colors: Option<[Vec4; 3]>, b: Vec2) -> f32 {
    let texel = match (texture, uvs) {
        (Some(t), Some(uv)) => t.sample_alpha(at(uv, b)),
        _ => 1.0,
    };
    let vertex = colors.map_or(1.0, |c| at(c, b).w);
    base_alpha * texel * vertex
}

impl Scene {
    fn texture(&self, index: Option<u32>) -> Option<&Texture> {
        index.and_then(|i| self.textures.get(i as usize))
    }

    /// The base colour's variation at barycentric `b` of `tri`: its texel times `COLOR_0`
    /// (1 without either). The material's `base_color` times this is the colour there.
    pub fn base_color_detail(&self, tri: &Triangle, b: Vec2) -> Vec3 {
        let m = self.material_of(tri);
        let texel = match (self.texture(m.base_color_texture), tri.uvs) {
            (Some(t), Some(uv)) => t.sample(at(uv, b)),
            _ => Vec3::ONE,
        };
        let vertex = tri.colors.map_or(Vec3::ONE, |c| at(c, b).truncate());
        texel * vertex
    }

    /// The emission's variation at `b`: the emissive texel (for an unlit material, the base
    /// colour's variation). The material's `emission` times this is the front face's radiance.
    pub fn emission_detail(&self, tri: &Triangle, b: Vec2) -> Vec3 {
        let m = self.material_of(tri);
        if m.unlit {
            return self.base_color_detail(tri, b);
        }
        match (self.texture(m.emissive_texture), tri.emissive_uvs) {
            (Some(t), Some(uv)) => t.sample(at(uv, b)),
            _ => Vec3::ONE,
        }
    }

    /// The alpha at `b`: `baseColorFactor`'s, times the base-colour texture's and `COLOR_0`'s.
    pub fn alpha_at(&self, tri: &Triangle, b: Vec2) -> f32 {
        let m = self.material_of(tri);
        alpha(m.base_alpha, self.texture(m.base_color_texture), tri.uvs, tri.colors, b)
    }

    /// Whether the surface is there at `b`: not cut away by its material's alpha mask.
    pub fn present_at(&self, tri: &Triangle, b: Vec2) -> bool {
        match self.material_of(tri).alpha_mode {
            AlphaMode::Opaque => true,
            AlphaMode::Mask { cutoff } => self.alpha_at(tri, b) >= cutoff,
        }
    }

    /// Whether anything of `tri`'s material varies over it (a texture, vertex colours, a mask):
    /// then neighbouring pixels on it cannot share their shading.
    pub fn varies_over(&self, tri: &Triangle) -> bool {
        let m = self.material_of(tri);
        (m.base_color_texture.is_some() && tri.uvs.is_some()) || (m.emissive_texture.is_some() && tri.emissive_uvs.is_some()) || tri.colors.is_some() || m.is_masked()
    }

    /// The holes of masked materials, for the ray queries; `None` when nothing is masked.
    pub fn cutouts(&self) -> Option<Cutouts> {
        if !self.materials.iter().any(Material::is_masked) {
            return None;
        }
        // Only the alpha channels of textures that masks read are kept.
        let textures = self
            .textures
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let read = self.materials.iter().any(|m| m.is_masked() && m.base_color_texture == Some(i as u32));
                (read && t.alpha.is_some()).then(|| Texture { texels: Vec::new(), ..t.clone() })
            })
            .collect();
        let mut masked = vec![u32::MAX; self.triangles.len()];
        let mut cuts = Vec::new();
        for (i, tri) in self.triangles.iter().enumerate() {
            let m = self.material_of(tri);
            if let AlphaMode::Mask { cutoff } = m.alpha_mode {
                masked[i] = cuts.len() as u32;
                cuts.push(Cut { base_alpha: m.base_alpha, cutoff, texture: m.base_color_texture, uvs: tri.uvs, colors: tri.colors });
            }
        }
        Some(Cutouts { masked, cuts, textures })
    }
}

/// One masked triangle's inputs.
#[derive(Clone, Debug)]
struct Cut {
    base_alpha: f32,
    cutoff: f32,
    texture: Option<u32>,
    uvs: Option<[Vec2; 3]>,
    colors: Option<[Vec4; 3]>,
}

/// The scene's alpha masks, owned, so that a ray query can hold them: which triangles are
/// masked and whether a point of one is there.
#[derive(Clone, Debug)]
pub struct Cutouts {
    /// Per triangle: its index in `cuts`, or `u32::MAX` where it is whole.
    masked: Vec<u32>,
    cuts: Vec<Cut>,
    textures: Vec<Option<Texture>>,
}

impl Cutouts {
    /// Per triangle, whether it is masked.
    pub fn masked(&self) -> Vec<bool> {
        self.masked.iter().map(|&m| m != u32::MAX).collect()
    }

    /// Whether triangle `t` is there at barycentric `b` (what [`Scene::present_at`] says).
    pub fn present(&self, t: u32, b: Vec2) -> bool {
        let Some(cut) = self.masked.get(t as usize).and_then(|&m| self.cuts.get(m as usize)) else { return true };
        let texture = cut.texture.and_then(|i| self.textures.get(i as usize)).and_then(Option::as_ref);
        alpha(cut.base_alpha, texture, cut.uvs, cut.colors, b) >= cut.cutoff
    }
}
