//! Synthetic pose graphs: the cube of Section 6.1, and the samplers of the generative model (10).
//!
//! Everything here is deterministic for a seed and uses only integer arithmetic, IEEE-exact
//! operations and the pure-Rust `libm` functions, so the same parameters give the same bytes on every
//! platform and in every version that keeps the algorithm documented below. Nothing depends on the
//! `rand` crate (whose `StdRng` algorithm is explicitly unstable).
//!
//! # Random numbers
//! * [`SplitMix64`] (Steele, Lea and Flood 2014): `state += 0x9E3779B97F4A7C15`, then the output is
//!   the standard SplitMix64 finaliser of the state.
//! * [`SplitMix64::uniform`]: the top 53 bits of the next output times 2^-53, in [0, 1);
//!   [`SplitMix64::uniform_open`] adds half an ulp: (k + 0.5) 2^-53, in (0, 1).
//! * [`SplitMix64::gaussian`]: Box-Muller with one uniform_open `u1` then one uniform `u2`:
//!   `sqrt(-2 ln u1) cos(2 pi u2)` (the sine half is discarded, so every Gaussian costs two draws).
//! * [`sample_von_mises`]`(lambda)`: vM(0, lambda) by Best and Fisher (1979) for
//!   `1e-8 <= lambda <= 1e6` (per try: uniform `u1`, uniform_open `u2`; after acceptance one uniform
//!   `u3` for the sign), uniform on [-pi, pi) for `lambda < 1e-8` (one uniform), and the Gaussian limit
//!   (61) N(0, 1/lambda) for `lambda > 1e6` (one Gaussian).
//! * [`sample_langevin`]`(d, kappa)`: Algorithm 4 of Appendix A: theta ~ vM(0, 2 kappa); in 3D then an
//!   axis uniform on S^2 from two uniforms (`z = 2 u - 1`, `phi = 2 pi u'`) and Rodrigues' formula.
//!
//! # The cube
//! See [`cube`] for the lattice walk, the edge order and the order in which random numbers are drawn.

mod g2o;
mod lattice;
mod noise;
mod rng;

pub use g2o::{
    angle_2d, quaternion_from_rotation, write_cube_g2o, write_g2o, write_g2o_edge, write_g2o_vertex,
};
pub use lattice::{cube, lattice_point, Cube, CubeParams, Orientation};
pub use noise::{
    identity, langevin_angular_sd, mat_mul, mat_tmul, mat_tvec, measure, rotation_2d,
    rotation_axis_angle, sample_langevin, sample_uniform_rotation, sample_unit_sphere,
    sample_von_mises, Frame,
};
pub use rng::SplitMix64;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn below_is_in_range() {
        let mut rng = SplitMix64::new(1);
        for n in [1u64, 2, 3, 7, 1 << 40] {
            for _ in 0..100 {
                assert!(rng.below(n) < n);
            }
        }
    }

    #[test]
    fn shepperd_round_trip() {
        let mut rng = SplitMix64::new(5);
        for _ in 0..200 {
            let r = sample_uniform_rotation(&mut rng, 3);
            let q = quaternion_from_rotation(&r);
            assert!(q[3] >= 0.0);
            let back = noise::rotation_from_quaternion(q);
            for k in 0..9 {
                assert!((back[k] - r[k]).abs() < 1e-14);
            }
        }
    }
}
