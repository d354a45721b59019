//! Typed materials, read from glTF's pbrMetallicRoughness and Khronos extensions as
//! ../shared/SCENES.md's table says, in its order of precedence.
//!
//! | kind | glTF fields read | defaults |
//! |---|---|---|
//! | [`MaterialKind::Translucent`] | `KHR_materials_diffuse_transmission`: `diffuseTransmissionFactor`, `diffuseTransmissionColorFactor` | 0, [1, 1, 1] |
//! | [`MaterialKind::ThinWindow`] | `KHR_materials_transmission` without `KHR_materials_volume` (or thickness 0); `KHR_materials_ior.ior` | ior 1.5 |
//! | [`MaterialKind::Glass`] | `KHR_materials_transmission` with `KHR_materials_volume.thicknessFactor` > 0 | ior 1.5 |
//! | [`MaterialKind::Mirror`] | `metallicFactor` 1 and `roughnessFactor` 0 | glTF's: 1, 1 |
//! | [`MaterialKind::GlossyMetal`] | `metallicFactor` 1 and 0 < `roughnessFactor` < 0.5 | |
//! | [`MaterialKind::Diffuse`] | anything else | |
//!
//! Every kind also reads `baseColorFactor` (default [1, 1, 1, 1]) times `baseColorTexture`,
//! `emissiveFactor` (default 0) times `KHR_materials_emissive_strength.emissiveStrength`
//! (default 1), and `doubleSided` (default false).

use glam::Vec3;

/// How a surface scatters light (the emission and base colour are in [`Material`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MaterialKind {
    /// Lambertian reflection with reflectance `base_color`.
    Diffuse,
    /// Lambertian reflection `base_color * (1 - transmission)` and Lambertian transmission
    /// `color * transmission` to the other face.
    Translucent { transmission: f32, color: Vec3 },
    /// A lossless thin dielectric slab of index `ior`.
    ThinWindow { ior: f32 },
    /// A closed smooth dielectric of index `ior`.
    Glass { ior: f32 },
    /// Perfect specular reflection with reflectance `base_color`, no Fresnel.
    Mirror,
    /// Specular reflection over a GGX lobe, alpha = roughness^2.
    GlossyMetal { roughness: f32 },
}

impl MaterialKind {
    /// Whether the kind scatters specularly (mirror, glossy metal, thin window, glass): pass one
    /// gives it no diffuse radiosity and carries its light by extended form factors; pass two
    /// traces it.
    pub fn is_specular(&self) -> bool {
        matches!(self, MaterialKind::ThinWindow { .. } | MaterialKind::Glass { .. } | MaterialKind::Mirror | MaterialKind::GlossyMetal { .. })
    }

    /// A short lower-case name, as used in messages and `radray info`.
    pub fn label(&self) -> &'static str {
        match self {
            MaterialKind::Diffuse => "diffuse",
            MaterialKind::Translucent { .. } => "translucent",
            MaterialKind::ThinWindow { .. } => "thin window",
            MaterialKind::Glass { .. } => "glass",
            MaterialKind::Mirror => "mirror",
            MaterialKind::GlossyMetal { .. } => "glossy metal",
        }
    }
}

/// A validated material: finite, non-negative, and never reflecting more than it receives.
#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    pub kind: MaterialKind,
    /// Linear RGB reflectance (the `baseColorFactor`), clamped so reflected plus transmitted <= 1.
    pub base_color: Vec3,
    /// Index into [`crate::Scene::textures`] of the base-colour texture, multiplied into it.
    pub base_color_texture: Option<u32>,
    /// Emitted radiance of the front face (W/m^2/sr per channel).
    pub emission: Vec3,
    /// Whether the back face reflects too (it never emits).
    pub double_sided: bool,
}

impl Material {
    /// glTF's "no material": here diffuse 0.8, one-sided (SCENES.md).
    pub fn default_diffuse() -> Material {
        Material {
            name: "(no material)".into(),
            kind: MaterialKind::Diffuse,
            base_color: Vec3::splat(0.8),
            base_color_texture: None,
            emission: Vec3::ZERO,
            double_sided: false,
        }
    }

    pub fn is_emitter(&self) -> bool {
        self.emission.max_element() > 0.0
    }

    /// Whether both faces receive light and have their own radiosity: double-sided materials and
    /// the two-faced kinds (translucent, window, glass), whatever the flag says.
    pub fn two_faced(&self) -> bool {
        self.double_sided
            || matches!(
                self.kind,
                MaterialKind::Translucent { .. } | MaterialKind::ThinWindow { .. } | MaterialKind::Glass { .. }
            )
    }
}
