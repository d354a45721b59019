//! Per-surface figures of a solution, as JSON or CSV text (the caller writes the file).
//!
//! For each surface and face: `name` (the glTF node's name, else the mesh's), `face`
//! (`"front"`/`"back"`), `area` (m^2), and the area-weighted means `radiosity` and
//! `irradiance` (W/m^2, `[r, g, b]`); beside them element and patch counts, solver iterations,
//! the error estimate and phase times.

use std::collections::BTreeMap;

use radray_scene::Scene;
use serde::Serialize;

use crate::mesh::Face;
use crate::{RadiositySolution, Stats};

/// The figures of one face of one surface.
#[derive(Clone, Debug, Serialize)]
pub struct SurfaceFigures {
    pub name: String,
    pub face: Face,
    pub area: f64,
    pub radiosity: [f64; 3],
    pub irradiance: [f64; 3],
    pub elements: usize,
}

/// The whole report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub scene: String,
    pub surfaces: Vec<SurfaceFigures>,
    #[serde(flatten)]
    pub stats: Stats,
}

impl Report {
    pub fn new(scene: &Scene, solution: &RadiositySolution) -> Report {
        // (surface, face) -> (area, sum A*B, sum A*H, elements)
        let mut acc: BTreeMap<(u32, bool), (f64, [f64; 3], [f64; 3], usize)> = BTreeMap::new();
        for &e in &solution.leaves {
            let el = &solution.mesh.elements[e as usize];
            let poly = &solution.mesh.polygons[el.polygon as usize];
            let entry = acc.entry((poly.surface, poly.face == Face::Back)).or_insert((0.0, [0.0; 3], [0.0; 3], 0));
            entry.0 += el.area;
            for c in 0..3 {
                entry.1[c] += el.area * solution.radiosity[e as usize][c] as f64;
                entry.2[c] += el.area * solution.irradiance[e as usize][c] as f64;
            }
            entry.3 += 1;
        }
        let surfaces = acc
            .into_iter()
            .map(|((s, back), (area, b, h, n))| SurfaceFigures {
                name: scene.surfaces[s as usize].name.clone(),
                face: if back { Face::Back } else { Face::Front },
                area,
                radiosity: b.map(|v| if area > 0.0 { v / area } else { 0.0 }),
                irradiance: h.map(|v| if area > 0.0 { v / area } else { 0.0 }),
                elements: n,
            })
            .collect();
        Report { scene: scene.source.clone(), surfaces, stats: solution.stats.clone() }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a report always serialises")
    }

    /// One row per surface and face.
    pub fn to_csv(&self) -> String {
        let mut out = String::from("name,face,area,radiosity_r,radiosity_g,radiosity_b,irradiance_r,irradiance_g,irradiance_b,elements\n");
        for s in &self.surfaces {
            let name = if s.name.contains([',', '"', '\n']) { format!("\"{}\"", s.name.replace('"', "\"\"")) } else { s.name.clone() };
            let face = if s.face == Face::Front { "front" } else { "back" };
            out += &format!(
                "{name},{face},{},{},{},{},{},{},{},{}\n",
                s.area, s.radiosity[0], s.radiosity[1], s.radiosity[2], s.irradiance[0], s.irradiance[1], s.irradiance[2], s.elements
            );
        }
        out
    }
}
