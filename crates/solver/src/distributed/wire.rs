//! The wire format: how a halo exchange writes cells and markers into bytes and reads them
//! back (little-endian `f64`s and `u64`s, in a fixed order per cell and per marker).

use rayon::prelude::*;

use super::*;
use crate::material::Material;
use crate::scene::DensityHandling;

/// A little-endian byte buffer of `f64`s.
#[derive(Default)]
pub struct Wire(pub Vec<u8>);

impl Wire {
    /// Appends one value.
    #[inline]
    pub fn put(&mut self, x: f64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }

    /// Appends every value.
    #[inline]
    pub fn put_all<'a>(&mut self, xs: impl Iterator<Item = &'a f64>) {
        for x in xs {
            self.put(*x);
        }
    }
}

/// Reads a [`Wire`]'s values in order.
pub struct WireReader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> WireReader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, at: 0 }
    }

    /// The next value.
    #[inline]
    pub fn get(&mut self) -> f64 {
        let b: [u8; 8] = self.bytes[self.at..self.at + 8]
            .try_into()
            .expect("8 bytes");
        self.at += 8;
        f64::from_le_bytes(b)
    }

    /// The next values into `xs`.
    #[inline]
    pub fn get_into<'b>(&mut self, xs: impl Iterator<Item = &'b mut f64>) {
        for x in xs {
            *x = self.get();
        }
    }

    /// Whether every value was read.
    pub fn done(&self) -> bool {
        self.at == self.bytes.len()
    }
}

/// Appends the independent state ([`marker_values`]) of the markers in cells whose index on axis
/// `a` is in `layers` (list order), their position on that axis shifted by `shift`.
pub(super) fn pack_markers<const D: usize>(
    mesh: &Mesh<D>,
    m: &Markers<D>,
    a: usize,
    layers: &std::ops::Range<usize>,
    shift: f64,
    out: &mut Wire,
) {
    let picked: Vec<bool> =
        m.x.par_iter()
            .map(|x| layers.contains(&mesh.cell_of(x)[a]))
            .collect();
    let count = picked.iter().filter(|&&p| p).count();
    out.0.reserve(count * 8 * marker_values(D));
    for (i, _) in picked.iter().enumerate().filter(|(_, &p)| p) {
        let mut x = m.x[i];
        if shift != 0.0 {
            x[a] += shift;
        }
        out.put_all(x.iter());
        out.put_all(m.X[i].iter());
        out.put_all(m.F[i].iter());
        out.put(m.V0[i]);
        out.put(f64::from(m.material[i]));
    }
}

/// Marker `i`'s whole state with position `x` (a state image's record, [`record_values`]).
pub(super) fn put_marker<const D: usize>(m: &Markers<D>, i: usize, x: &Vector<D>, out: &mut Wire) {
    out.put_all(x.iter());
    out.put_all(m.X[i].iter());
    out.put_all(m.F[i].iter());
    out.put(m.V0[i]);
    out.put(m.volume[i]);
    out.put(f64::from(m.material[i]));
    out.put(m.rho[i]);
    out.put_all(m.sigma[i].iter());
    out.put(m.c[i]);
}

/// Appends the markers [`pack_markers`] wrote, their current volume, ρ, σ and c computed from F
/// by [`Markers::push`] — the function the marker update's values come from, so the same bytes.
pub(super) fn unpack_markers<const D: usize>(
    m: &mut Markers<D>,
    materials: &[Material],
    density: DensityHandling,
    bytes: &[u8],
) {
    let count = bytes.len() / (8 * marker_values(D));
    m.reserve(count);
    let mut r = WireReader::new(bytes);
    while !r.done() {
        let mut x = Vector::<D>::zeros();
        r.get_into(x.iter_mut());
        let mut xr = Vector::<D>::zeros();
        r.get_into(xr.iter_mut());
        let mut f = nalgebra::Matrix3::<f64>::zeros();
        r.get_into(f.iter_mut());
        let v0 = r.get();
        let material = r.get() as u16;
        m.push(
            x,
            xr,
            f,
            v0,
            material,
            &materials[material as usize],
            density,
        );
    }
}
