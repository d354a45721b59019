//! radray-optics: how specular surfaces scatter light, and the random numbers both passes draw.
//!
//! Pass one (extended form factors, `radray-radiosity`) and pass two (the Whitted tracer,
//! `radray-trace`) must agree exactly on what a mirror, a pane, glass or a glossy metal does, or
//! light would be counted differently by the pass that shoots it and the pass that sees it. So
//! both call this crate and neither matches on the specular kinds itself:
//! - [`scatter`]: the one specular model. [`scatter()`] turns a material, the face a ray met and
//!   the ray's direction into a [`Scatter`]: a mirror direction, a GGX lobe, a
//!   reflection/transmission split (Fresnel at glass, R'/T' at a pane) or a total internal
//!   reflection (which spends no depth), with the back-face rules of ../shared/SCENES.md;
//!   [`scatter_shaded`] is the same with a smooth mesh's shading normal, and the rule for
//!   directions it sends through the geometric surface;
//! - [`dielectric`]: Fresnel's reflectance, the thin slab's R' and T', reflection and
//!   refraction;
//! - [`ggx`]: the GGX lobe of glossy metals, sampled by visible normals (Heitz 2018), and its
//!   density;
//! - [`sampling`]: [`Rng`] (SplitMix64, seeded from what it samples), stratified points, frames,
//!   and cones of directions (the frustum of pass two, the object cones of pass one).
//!
//! The samplers are tested against their densities by chi-square tests (`tests/chi2.rs`).

pub mod dielectric;
pub mod ggx;
pub mod sampling;
pub mod scatter;

pub use dielectric::{fresnel_dielectric, reflect, refract, thin_slab};
pub use ggx::{ggx_cos_weighted, ggx_pdf, sample_ggx};
pub use sampling::{frame, spherical_triangle_sample, spherical_triangle_solid_angle, stratified, Rng};
pub use scatter::{sample_shaded, scatter, scatter_shaded, Scatter, Transport};
