//! Void handling (DESIGN.md §3): velocity extended from the solid into a band of two cells, so
//! that markers near a free surface see the solid's velocity; cells beyond the band get zero.
//!
//! Our choice of extension (the paper is silent): each band cell takes the mean velocity of its
//! face neighbours in the previous layer (solid for the first layer, first layer for the second),
//! a Jacobi sweep that does not depend on the order cells are visited in.

use rayon::prelude::*;

use crate::mesh::{Mesh, Vector};

/// Cell status, padded storage.
pub const VOID: u8 = 0;
/// A cell with φ ≥ the void fraction.
pub const SOLID: u8 = 1;
/// First band layer.
pub const BAND1: u8 = 2;
/// Second band layer.
pub const BAND2: u8 = 3;

/// Classifies void cells into the two band layers around `SOLID` cells (in place on the padded
/// status array; ghosts stay as they are).
pub fn classify_band<const D: usize>(mesh: &Mesh<D>, status: &mut [u8], scratch: &mut Vec<u8>) {
    for (layer, from) in [(BAND1, SOLID), (BAND2, BAND1)] {
        scratch.clear();
        scratch.extend_from_slice(status);
        let snapshot = &*scratch;
        let updates: Vec<(usize, u8)> = mesh
            .interior
            .par_iter()
            .filter_map(|&p| {
                if snapshot[p] != VOID {
                    return None;
                }
                let touches = (0..D).any(|a| {
                    let s = mesh.stride[a];
                    snapshot[p - s] == from || snapshot[p + s] == from
                });
                touches.then_some((p, layer))
            })
            .collect();
        for (p, l) in updates {
            status[p] = l;
        }
    }
}

/// Extends the velocity into the band cells: layer by layer, the mean of the face neighbours of
/// the layer before. Cells still `VOID` get zero velocity.
pub fn extend_velocity<const D: usize>(mesh: &Mesh<D>, status: &[u8], v: &mut [Vector<D>]) {
    for (layer, from) in [(BAND1, SOLID), (BAND2, BAND1)] {
        let snapshot: &[Vector<D>] = v;
        let values: Vec<(usize, Vector<D>)> = mesh
            .interior
            .par_iter()
            .filter(|&&p| status[p] == layer)
            .map(|&p| {
                let mut sum = Vector::<D>::zeros();
                let mut count = 0.0;
                for a in 0..D {
                    let s = mesh.stride[a];
                    for q in [p - s, p + s] {
                        if status[q] == from {
                            sum += snapshot[q];
                            count += 1.0;
                        }
                    }
                }
                (p, sum / count)
            })
            .collect();
        for (p, val) in values {
            v[p] = val;
        }
    }
    for &p in &mesh.interior {
        if status[p] == VOID {
            v[p] = Vector::<D>::zeros();
        }
    }
}
