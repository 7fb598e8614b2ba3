//! Feasible regions: where a candidate point may lie, how a stray trial is
//! brought back, and how a fresh random point is drawn.
//!
//! The optimiser only talks to the [`Region`] trait, so a new region (for
//! instance the planning disk intersected with half-planes) is a new type,
//! not a change to EABC.

use rand::Rng;
use std::f64::consts::TAU;
use thiserror::Error;

/// A closed feasible set in R^D.
///
/// Contract: after `project(x)` or `sample(rng, x)`, `contains(x)` holds.
pub trait Region {
    /// The dimension D.
    fn dim(&self) -> usize;
    /// Whether `x` lies in the region.
    fn contains(&self, x: &[f64]) -> bool;
    /// Moves `x` to a point of the region, leaving points already inside
    /// unchanged. Both regions here use the Euclidean projection (nearest
    /// feasible point).
    fn project(&self, x: &mut [f64]);
    /// Writes a random point of the region into `out`.
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]);
}

/// Why a region could not be built.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum RegionBuildError {
    /// A box needs at least one dimension.
    #[error("a region needs at least one dimension")]
    NoDimensions,
    /// Bounds of different lengths were given.
    #[error("lower bound has {lower} entries but upper bound has {upper}")]
    LengthMismatch {
        /// Entries in the lower bound.
        lower: usize,
        /// Entries in the upper bound.
        upper: usize,
    },
    /// A bound is not finite or the lower bound exceeds the upper one.
    #[error("bad bounds in dimension {dim}: [{lower}, {upper}]")]
    BadBounds {
        /// The offending dimension.
        dim: usize,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
    },
    /// The disk's centre is not finite or its radius is negative or not finite.
    #[error("bad disk: centre ({x}, {y}), radius {radius}")]
    BadDisk {
        /// Centre x.
        x: f64,
        /// Centre y.
        y: f64,
        /// Radius.
        radius: f64,
    },
}

/// The box `[LB, UB]` (per-dimension bounds), the test functions' domain.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxRegion {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl BoxRegion {
    /// A box with per-dimension bounds.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, RegionBuildError> {
        if lower.is_empty() {
            return Err(RegionBuildError::NoDimensions);
        }
        if lower.len() != upper.len() {
            return Err(RegionBuildError::LengthMismatch {
                lower: lower.len(),
                upper: upper.len(),
            });
        }
        for (dim, (&lo, &hi)) in lower.iter().zip(&upper).enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(RegionBuildError::BadBounds {
                    dim,
                    lower: lo,
                    upper: hi,
                });
            }
        }
        Ok(Self { lower, upper })
    }

    /// The cube `[lower, upper]^dim`.
    pub fn cube(dim: usize, lower: f64, upper: f64) -> Result<Self, RegionBuildError> {
        Self::new(vec![lower; dim], vec![upper; dim])
    }

    /// Lower bounds.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper bounds.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }
}

impl Region for BoxRegion {
    fn dim(&self) -> usize {
        self.lower.len()
    }

    fn contains(&self, x: &[f64]) -> bool {
        x.len() == self.lower.len()
            && x.iter()
                .zip(self.lower.iter().zip(&self.upper))
                .all(|(&v, (&lo, &hi))| lo <= v && v <= hi)
    }

    /// Open point "trial outside the box" (SPEC §2): clamp each coordinate,
    /// which is the Euclidean projection onto a box. A NaN coordinate goes
    /// to the lower bound.
    fn project(&self, x: &mut [f64]) {
        for (v, (&lo, &hi)) in x.iter_mut().zip(self.lower.iter().zip(&self.upper)) {
            *v = if v.is_nan() { lo } else { v.clamp(lo, hi) };
        }
    }

    /// `LB + phi3 .* (UB - LB)`, `phi3 ~ U[0,1)^D` (paper eq. 13).
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]) {
        for (v, (&lo, &hi)) in out.iter_mut().zip(self.lower.iter().zip(&self.upper)) {
            // min() guards the last-ulp rounding of lo + u * (hi - lo).
            *v = (lo + rng.gen::<f64>() * (hi - lo)).min(hi);
        }
    }
}

/// The planning disk `||X - Xc|| <= r` in the plane (SPEC §1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disk {
    center: [f64; 2],
    radius: f64,
}

impl Disk {
    /// A disk with a finite centre and a finite radius `>= 0`.
    pub fn new(center: [f64; 2], radius: f64) -> Result<Self, RegionBuildError> {
        if !(center[0].is_finite() && center[1].is_finite() && radius.is_finite() && radius >= 0.0)
        {
            return Err(RegionBuildError::BadDisk {
                x: center[0],
                y: center[1],
                radius,
            });
        }
        Ok(Self { center, radius })
    }

    /// The centre Xc.
    pub fn center(&self) -> [f64; 2] {
        self.center
    }

    /// The radius r.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    fn offset_norm(&self, x: &[f64]) -> f64 {
        let (dx, dy) = (x[0] - self.center[0], x[1] - self.center[1]);
        (dx * dx + dy * dy).sqrt()
    }
}

impl Region for Disk {
    fn dim(&self) -> usize {
        2
    }

    fn contains(&self, x: &[f64]) -> bool {
        x.len() == 2 && self.offset_norm(x) <= self.radius
    }

    /// Open point "trial outside the disk" (SPEC §2): project radially onto
    /// the boundary circle (the nearest feasible point). Clamping x and y
    /// separately would bias trials towards the diagonals; reflecting would
    /// throw away the direction the bee was heading in. Because `c + d*s` is
    /// rounded, the scale is shrunk until the rounded point really is inside,
    /// and a NaN trial goes to the centre.
    fn project(&self, x: &mut [f64]) {
        let n = self.offset_norm(x);
        if n <= self.radius {
            return;
        }
        let [cx, cy] = self.center;
        let (dx, dy) = (x[0] - cx, x[1] - cy);
        if n.is_finite() {
            let mut s = self.radius / n;
            for _ in 0..64 {
                x[0] = cx + dx * s;
                x[1] = cy + dy * s;
                if self.offset_norm(x) <= self.radius {
                    return;
                }
                s *= 1.0 - 1.0 / 1024.0;
            }
        }
        x[0] = cx;
        x[1] = cy;
    }

    /// The paper's initialisation (eq. 2): `Xc + phi*r*(cos t, sin t)`,
    /// `t ~ U[0, 2pi)`, `phi ~ U[0, 1)`. It is denser near the centre than a
    /// uniform disk; we keep it because it is the paper's, and it also serves
    /// the scout and new individuals so that all random points share one law.
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]) {
        let t = rng.gen::<f64>() * TAU;
        let phi = rng.gen::<f64>();
        out[0] = self.center[0] + phi * self.radius * t.cos();
        out[1] = self.center[1] + phi * self.radius * t.sin();
        self.project(out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn box_clamps_outside_points_and_keeps_inside_ones() {
        let b = BoxRegion::cube(3, -1.0, 2.0).unwrap();
        let mut x = [-5.0, 0.5, f64::NAN];
        b.project(&mut x);
        assert_eq!(x, [-1.0, 0.5, -1.0]);
        let mut y = [3.0, 2.0, -1.0];
        b.project(&mut y);
        assert_eq!(y, [2.0, 2.0, -1.0]);
        assert!(b.contains(&y));
        assert!(!b.contains(&[0.0, 0.0]));
    }

    #[test]
    fn box_rejects_bad_bounds() {
        assert_eq!(
            BoxRegion::cube(0, 0.0, 1.0),
            Err(RegionBuildError::NoDimensions)
        );
        assert!(BoxRegion::cube(2, 1.0, 0.0).is_err());
        assert!(BoxRegion::new(vec![0.0], vec![1.0, 2.0]).is_err());
        assert!(BoxRegion::cube(2, f64::NEG_INFINITY, 0.0).is_err());
    }

    #[test]
    fn disk_projects_radially_onto_the_boundary() {
        let d = Disk::new([1.0, 1.0], 0.5).unwrap();
        let mut x = [4.0, 5.0]; // offset (3, 4), length 5
        d.project(&mut x);
        assert!(d.contains(&x));
        assert!((x[0] - 1.3).abs() < 1e-12 && (x[1] - 1.4).abs() < 1e-12);
        let mut inside = [1.1, 0.9];
        d.project(&mut inside);
        assert_eq!(inside, [1.1, 0.9]);
        let mut nan = [f64::NAN, 0.0];
        d.project(&mut nan);
        assert_eq!(nan, [1.0, 1.0]);
        assert!(Disk::new([0.0, 0.0], -1.0).is_err());
    }

    #[test]
    fn disk_projection_is_inside_even_far_from_the_origin() {
        let d = Disk::new([1.0e6 + 0.1, -3.0e5], 0.146).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..1000 {
            let mut x = [
                1.0e6 + rng.gen_range(-1.0..1.0),
                -3.0e5 + rng.gen_range(-1.0..1.0),
            ];
            d.project(&mut x);
            assert!(d.contains(&x), "{x:?}");
        }
    }

    #[test]
    fn samples_lie_in_their_region() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let b = BoxRegion::cube(4, -65.536, 65.536).unwrap();
        let d = Disk::new([0.3, -0.2], 0.146).unwrap();
        let mut x = [0.0; 4];
        let mut y = [0.0; 2];
        for _ in 0..1000 {
            b.sample(&mut rng, &mut x);
            d.sample(&mut rng, &mut y);
            assert!(b.contains(&x) && d.contains(&y));
        }
    }
}
