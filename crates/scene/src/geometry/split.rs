//! Cutting a triangle into convex pieces, in its own barycentric coordinates: a plane's signed
//! distance, or the side of a line in the triangle's plane, is affine over the triangle, so it is
//! given by its values at the three vertices and clipping against it is exact. Pieces become
//! sub-triangles that carry every attribute of the original, interpolated.

use glam::{DVec3, Vec2, Vec3, Vec4};

use crate::Triangle;

/// A point of the triangle by its barycentric weights of vertices 0, 1, 2.
pub(crate) type Bary = DVec3;

/// A convex polygon of barycentric points, in order.
pub(crate) type Piece = Vec<Bary>;

/// The whole triangle as a piece.
pub(crate) fn whole() -> Piece {
    vec![DVec3::X, DVec3::Y, DVec3::Z]
}

/// Splits convex `piece` by the affine function with values `at` at the triangle's vertices:
/// the part where it is at most 0, and the part where it is above 0 (either may be empty).
pub(crate) fn clip(piece: &Piece, at: DVec3) -> (Piece, Piece) {
    let value = |b: &Bary| b.dot(at);
    let (mut below, mut above) = (Vec::new(), Vec::new());
    for k in 0..piece.len() {
        let (p, q) = (piece[k], piece[(k + 1) % piece.len()]);
        let (vp, vq) = (value(&p), value(&q));
        // A point on the line belongs to both parts.
        if vp <= 0.0 {
            below.push(p);
        }
        if vp >= 0.0 {
            above.push(p);
        }
        if (vp < 0.0 && vq > 0.0) || (vp > 0.0 && vq < 0.0) {
            let s = vp / (vp - vq);
            let x = p + (q - p) * s;
            below.push(x);
            above.push(x);
        }
    }
    (if below.len() >= 3 { below } else { Vec::new() }, if above.len() >= 3 { above } else { Vec::new() })
}

/// The share of the triangle's area a piece covers (the barycentric triangle's area is 1/2).
pub(crate) fn share(piece: &Piece) -> f64 {
    let mut twice = 0.0;
    for k in 1..piece.len().saturating_sub(1) {
        // In barycentric space (b1, b2) the map to the triangle is affine with Jacobian twice
        // its area, so areas scale alike.
        let (a, b, c) = (piece[0], piece[k], piece[k + 1]);
        twice += ((b.y - a.y) * (c.z - a.z) - (c.y - a.y) * (b.z - a.z)).abs();
    }
    twice
}

/// The centroid of a piece (of its vertices: inside it, as it is convex).
pub(crate) fn centroid(piece: &Piece) -> Bary {
    piece.iter().fold(DVec3::ZERO, |s, p| s + *p) / piece.len() as f64
}

/// The piece's sub-triangles (a fan), each with `t`'s attributes interpolated; slivers of less
/// than `min_share` of `t`'s area are left out.
pub(crate) fn triangles(t: &Triangle, piece: &Piece, min_share: f64, out: &mut Vec<Triangle>) {
    for k in 1..piece.len().saturating_sub(1) {
        let corners = [piece[0], piece[k], piece[k + 1]];
        if share(&corners.to_vec()) < min_share {
            continue;
        }
        out.push(sub_triangle(t, corners));
    }
}

/// The triangle of `t` at barycentric `corners`, in `t`'s winding.
pub(crate) fn sub_triangle(t: &Triangle, corners: [Bary; 3]) -> Triangle {
    // Keep the original winding: the sub-triangle's normal must point where `t`'s does.
    let area = |c: &[Bary; 3]| (c[1].y - c[0].y) * (c[2].z - c[0].z) - (c[2].y - c[0].y) * (c[1].z - c[0].z);
    let corners = if area(&corners) < 0.0 { [corners[0], corners[2], corners[1]] } else { corners };
    let mix3 = |v: [Vec3; 3], b: Bary| (v[0].as_dvec3() * b.x + v[1].as_dvec3() * b.y + v[2].as_dvec3() * b.z).as_vec3();
    let mix2 = |v: [Vec2; 3], b: Bary| (v[0].as_dvec2() * b.x + v[1].as_dvec2() * b.y + v[2].as_dvec2() * b.z).as_vec2();
    let mix4 = |v: [Vec4; 3], b: Bary| (v[0].as_dvec4() * b.x + v[1].as_dvec4() * b.y + v[2].as_dvec4() * b.z).as_vec4();
    Triangle {
        positions: corners.map(|b| mix3(t.positions, b)),
        uvs: t.uvs.map(|uv| corners.map(|b| mix2(uv, b))),
        emissive_uvs: t.emissive_uvs.map(|uv| corners.map(|b| mix2(uv, b))),
        colors: t.colors.map(|c| corners.map(|b| mix4(c, b))),
        normals: t.normals.map(|n| corners.map(|b| mix3(n, b).normalize_or(n[0]))),
        ..*t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clip_conserves_area_and_attributes() {
        let t = Triangle {
            positions: [Vec3::ZERO, Vec3::X * 2.0, Vec3::Y * 2.0],
            uvs: Some([Vec2::ZERO, Vec2::X, Vec2::Y]),
            emissive_uvs: None,
            colors: None,
            normals: None,
            surface: 0,
            hidden: [false; 2],
        };
        // x - 0.5 at the vertices: -0.5, 1.5, -0.5.
        let (below, above) = clip(&whole(), DVec3::new(-0.5, 1.5, -0.5));
        assert!((share(&below) + share(&above) - 1.0).abs() < 1e-12);
        assert!((share(&above) - 0.75f64.powi(2)).abs() < 1e-12, "{}", share(&above));
        let mut out = Vec::new();
        triangles(&t, &above, 1e-9, &mut out);
        for s in &out {
            // Every vertex keeps u = x / 2 and the winding.
            for k in 0..3 {
                assert!((s.uvs.unwrap()[k].x - s.positions[k].x / 2.0).abs() < 1e-6);
                assert!(s.positions[k].x >= 0.5 - 1e-6);
            }
            assert!(s.cross().z > 0.0);
        }
    }
}
