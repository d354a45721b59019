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
//! Every kind also reads `baseColorFactor` (default [1, 1, 1, 1]) times `baseColorTexture` times
//! the primitive's `COLOR_0`, `emissiveFactor` (default 0) times `emissiveTexture` times
//! `KHR_materials_emissive_strength.emissiveStrength` (default 1), each texture through its own
//! `texCoord` set and `KHR_texture_transform`, `alphaMode` with `alphaCutoff` (default 0.5; BLEND
//! is read as MASK at 0.5, with a warning) and `doubleSided` (default false).
//!
//! `KHR_materials_unlit` makes a surface an emitter of its base colour (factor, texture and
//! `COLOR_0`) as radiance in W/m^2/sr, reflecting nothing: an unlit surface shows its colour
//! whatever lights it, and in a radiosity solution that is a light of that radiance.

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

/// How a material's alpha is used (glTF `alphaMode`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaMode {
    /// Alpha is ignored: the surface is whole.
    Opaque,
    /// Points whose alpha is below `cutoff` are not there: rays pass them in both passes, and
    /// they neither reflect nor emit.
    Mask { cutoff: f32 },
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
    /// Index into [`crate::Scene::textures`] of the emissive texture, multiplied into `emission`.
    pub emissive_texture: Option<u32>,
    /// Emitted radiance of the front face (W/m^2/sr per channel): `emissiveFactor` times the
    /// strength, before the emissive texture.
    pub emission: Vec3,
    /// Whether `COLOR_0` (and, for an unlit material, the base-colour texture) multiplies the
    /// emission too: true only for `KHR_materials_unlit`, whose emission is its base colour.
    pub unlit: bool,
    /// `baseColorFactor`'s alpha, times the base-colour texture's and `COLOR_0`'s.
    pub base_alpha: f32,
    /// Where the surface is cut away (`alphaMode`).
    pub alpha_mode: AlphaMode,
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
            emissive_texture: None,
            emission: Vec3::ZERO,
            unlit: false,
            base_alpha: 1.0,
            alpha_mode: AlphaMode::Opaque,
            double_sided: false,
        }
    }

    pub fn is_emitter(&self) -> bool {
        self.emission.max_element() > 0.0
    }

    /// Whether holes are cut where the alpha is below a cutoff (`alphaMode` MASK, or BLEND read
    /// as MASK).
    pub fn is_masked(&self) -> bool {
        matches!(self.alpha_mode, AlphaMode::Mask { .. })
    }

    /// Whether a surface of this material looks different from one of `other` (its name aside):
    /// where coincident faces differ so, which one shows is arbitrary, and a warning says so.
    pub fn differs_from(&self, other: &Material) -> bool {
        self.kind != other.kind
            || self.base_color != other.base_color
            || self.base_color_texture != other.base_color_texture
            || self.emissive_texture != other.emissive_texture
            || self.emission != other.emission
            || self.unlit != other.unlit
            || self.base_alpha != other.base_alpha
            || self.alpha_mode != other.alpha_mode
            || self.double_sided != other.double_sided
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
