//! What the scene contract makes of a file's geometry before either pass sees it: triangles that
//! pierce others are split where they cross them ([`pierce`]), then coincident faces become one
//! sheet, each side of it shown by exactly one face ([`sheets`], ../shared/SCENES.md "sides").
//! Both passes and the ray queries then see the same, consistent geometry.

mod index;
mod pierce;
mod sheets;
mod split;

use glam::{DVec2, DVec3};

use crate::Scene;

/// Points within this share of the scene's bounding-box diagonal of a plane lie on it, for the
/// two rules here: ten times [`crate::VERTEX_TOLERANCE`], since coincident faces placed by two
/// transforms differ by a few of their coordinates' float steps, and the size below which the
/// ray queries cannot tell two planes apart either (radray-accel's 1e-3 of a diagonal of 1024).
pub const SHEET_TOLERANCE: f64 = 1e-6;

/// Applies both rules to `scene` and returns a warning for each that changed something.
pub(crate) fn apply(scene: &mut Scene) -> Vec<String> {
    let mut warnings = Vec::new();
    if scene.triangles.is_empty() {
        return warnings;
    }
    let tolerance = scene.diagonal() as f64 * SHEET_TOLERANCE;
    let name = |scene: &Scene, s: u32| scene.surfaces[s as usize].name.clone();
    let pierced = pierce::split(&mut scene.triangles, tolerance);
    let keys = scene.vertex_keys();
    scene.cut_edges = pierced.cut_edges.iter().map(|&[a, b]| crate::edge_key(keys.key(a), keys.key(b))).collect();
    if let Some((cut, by)) = pierced.example {
        warnings.push(format!(
            "{} triangle(s) pierce others and are split where they cross them, into {} (first: surface '{}' through '{}'), so that no light passes along them from one side to the other",
            pierced.cut,
            pierced.pieces,
            name(scene, cut),
            name(scene, by)
        ));
    }
    let by_surface: Vec<&crate::Material> = scene.surfaces.iter().map(|s| &scene.materials[s.material as usize]).collect();
    let sheets = sheets::resolve(&mut scene.triangles, &by_surface, tolerance);
    if sheets.pairs > 0 {
        let differing = match sheets.example {
            Some((shown, other)) => format!("; {} pair(s) differ in material, where which one shows is arbitrary (first: '{}' shows over '{}')", sheets.differing, name(scene, shown), name(scene, other)),
            None => String::new(),
        };
        warnings.push(format!(
            "{} pair(s) of coincident coplanar triangles overlap: each overlap is one sheet, shown on each side by one face ({} triangle(s) dropped as hidden on both sides, {} split where hidden in part){differing}",
            sheets.pairs, sheets.dropped, sheets.split
        ));
    }
    warnings
}

/// A triangle in f64, with its plane and a frame of that plane.
pub(crate) struct Frame {
    pub corners: [DVec3; 3],
    /// Unit normal (zero for a degenerate triangle) and the plane's offset, `normal . p`.
    pub normal: DVec3,
    pub offset: f64,
    pub area: f64,
    /// An orthonormal basis of the plane, and the corners in it.
    u: DVec3,
    v: DVec3,
    pub flat_corners: [DVec2; 3],
    /// +1 where the flat corners run counter-clockwise, -1 where clockwise.
    pub orientation: f64,
}

impl Frame {
    pub fn of(t: &crate::Triangle) -> Frame {
        let corners = t.positions.map(|p| p.as_dvec3());
        let cross = (corners[1] - corners[0]).cross(corners[2] - corners[0]);
        let normal = cross.normalize_or_zero();
        let (u, v) = if normal == DVec3::ZERO { (DVec3::X, DVec3::Y) } else { normal.any_orthonormal_pair() };
        let flat_corners = corners.map(|p| DVec2::new(p.dot(u), p.dot(v)));
        let orientation = (flat_corners[1] - flat_corners[0]).perp_dot(flat_corners[2] - flat_corners[0]).signum();
        Frame { corners, normal, offset: normal.dot(corners[0]), area: 0.5 * cross.length(), u, v, flat_corners, orientation }
    }

    /// A point's coordinates in the plane's basis.
    pub fn flat(&self, p: DVec3) -> DVec2 {
        DVec2::new(p.dot(self.u), p.dot(self.v))
    }

    /// The barycentric weights of vertices 0, 1, 2 of a point in the plane.
    pub fn barycentric(&self, p: DVec3) -> DVec3 {
        let [c0, c1, c2] = self.flat_corners;
        let (e1, e2, d) = (c1 - c0, c2 - c0, self.flat(p) - c0);
        let det = e1.perp_dot(e2);
        if det == 0.0 {
            return DVec3::X;
        }
        let (b1, b2) = (d.perp_dot(e2) / det, e1.perp_dot(d) / det);
        DVec3::new(1.0 - b1 - b2, b1, b2)
    }

    /// The triangle's bounding box, grown by `pad`.
    pub fn bounds(&self, pad: f64) -> (DVec3, DVec3) {
        let lo = self.corners[0].min(self.corners[1]).min(self.corners[2]) - DVec3::splat(pad);
        let hi = self.corners[0].max(self.corners[1]).max(self.corners[2]) + DVec3::splat(pad);
        (lo, hi)
    }
}
