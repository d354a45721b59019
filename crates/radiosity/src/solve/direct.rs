//! A dense direct solve, (I - diag(rho) F M) B = E with M the leaf-to-patch averaging, by LU
//! decomposition with partial pivoting in f64, one channel at a time. O(n^3): for small systems,
//! as the oracle the iterative solvers are tested against.

use glam::DVec3;

use super::{Solution, System};

/// The most leaf elements the direct solver takes (a 3000^2 matrix is 72 MB and about ten seconds).
pub const DIRECT_MAX_ELEMENTS: usize = 3000;

pub(super) fn solve(sys: &System) -> Result<Solution, crate::Error> {
    let n = sys.leaves.len();
    if n > DIRECT_MAX_ELEMENTS {
        return Err(crate::Error::TooLarge(format!("the direct solver takes at most {DIRECT_MAX_ELEMENTS} elements and this mesh has {n}; use --solver gauss-seidel or a larger --element-size")));
    }
    // The leaves of each patch with their area shares.
    let mut members: Vec<Vec<(usize, f64)>> = vec![Vec::new(); sys.patch_area.len()];
    for k in 0..n {
        let p = sys.patch_of[k] as usize;
        members[p].push((k, sys.area[k] / sys.patch_area[p]));
    }
    // G = F M: the coupling of leaf e to leaf k, independent of the channel.
    let mut g = vec![0.0f64; n * n];
    for e in 0..n {
        for &(j, f) in sys.row(e) {
            for &(k, share) in &members[j as usize] {
                g[e * n + k] += f as f64 * share;
            }
        }
    }
    let mut out = vec![DVec3::ZERO; n];
    for c in 0..3 {
        let mut a = vec![0.0f64; n * n];
        // The extended form factors' coupling in this channel, leaf to leaf.
        let ext = |e: usize, a: &mut [f64], scale: f64, row: usize| {
            for &(j, f) in sys.extended_row(e) {
                for &(k, share) in &members[j as usize] {
                    a[row * n + k] -= scale * f[c] as f64 * share;
                }
            }
        };
        for e in 0..n {
            let rho = sys.reflectance[e][c];
            for k in 0..n {
                a[e * n + k] = -rho * g[e * n + k];
            }
            ext(e, &mut a, rho, e);
            // Translucent: tau_e times what the twin on the other face gathers.
            let t = sys.twin[e];
            if t != u32::MAX {
                let tau = sys.transmittance[e][c];
                for k in 0..n {
                    a[e * n + k] -= tau * g[t as usize * n + k];
                }
                ext(t as usize, &mut a, tau, e);
            }
            a[e * n + e] += 1.0;
        }
        let mut x: Vec<f64> = sys.initial().iter().map(|v| v[c]).collect();
        lu_solve(&mut a, &mut x, n).map_err(|_| crate::Error::Singular)?;
        for e in 0..n {
            out[e][c] = x[e];
        }
    }
    Ok(Solution { radiosity: out, iterations: 1, error_estimate: 0.0, converged: true, interrupted: false })
}

/// Solves A x = b in place (A is row-major n x n and is overwritten).
fn lu_solve(a: &mut [f64], b: &mut [f64], n: usize) -> Result<(), ()> {
    for col in 0..n {
        let pivot = (col..n).max_by(|&i, &j| a[i * n + col].abs().total_cmp(&a[j * n + col].abs())).unwrap();
        if a[pivot * n + col].abs() < 1e-300 {
            return Err(());
        }
        if pivot != col {
            for k in 0..n {
                a.swap(pivot * n + k, col * n + k);
            }
            b.swap(pivot, col);
        }
        let d = a[col * n + col];
        for row in col + 1..n {
            let factor = a[row * n + col] / d;
            if factor == 0.0 {
                continue;
            }
            for k in col..n {
                a[row * n + k] -= factor * a[col * n + k];
            }
            b[row] -= factor * b[col];
        }
    }
    for row in (0..n).rev() {
        let mut s = b[row];
        for k in row + 1..n {
            s -= a[row * n + k] * b[k];
        }
        b[row] = s / a[row * n + row];
    }
    Ok(())
}
