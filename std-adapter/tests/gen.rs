//! Tests of the cube generator and the samplers of the generative model (10).
#![allow(clippy::needless_range_loop)] // Matrix code indexes several arrays by the same index.

use sesync_core::graph::{Edge, Graph, GraphStorage, Pose};
use sesync_std::gen::*;

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn g2o_bytes(p: &CubeParams) -> Vec<u8> {
    let mut out = Vec::new();
    write_cube_g2o(p, &mut out).unwrap();
    out
}

/// Rotation angle of a column-major d x d rotation.
fn angle(d: usize, r: &[f64; 9]) -> f64 {
    if d == 2 {
        r[1].atan2(r[0]).abs()
    } else {
        let c = ((r[0] + r[4] + r[8] - 1.0) / 2.0).clamp(-1.0, 1.0);
        // acos is ill-conditioned near 0: use atan2 of the skew part's norm.
        let sx = r[5] - r[7];
        let sy = r[6] - r[2];
        let sz = r[1] - r[3];
        let s = 0.5 * (sx * sx + sy * sy + sz * sz).sqrt();
        s.atan2(c)
    }
}

#[test]
fn same_seed_same_bytes_different_seed_different_bytes() {
    for d in [2, 3] {
        let mut p = CubeParams::new(d, 4, 42);
        p.p_lc = 0.3;
        let a = g2o_bytes(&p);
        let b = g2o_bytes(&p);
        assert_eq!(a, b);
        p.seed = 43;
        let c = g2o_bytes(&p);
        assert_ne!(a, c);
        p.orientation = Orientation::Random;
        assert_eq!(g2o_bytes(&p), g2o_bytes(&p));
    }
}

/// Pins the documented algorithm: a change here means data sets generated earlier can no longer be
/// regenerated from their parameters.
#[test]
fn output_is_pinned() {
    let mut p = CubeParams::new(3, 3, 7);
    p.p_lc = 0.5;
    let bytes = g2o_bytes(&p);
    let text = String::from_utf8(bytes.clone()).unwrap();
    let first = text.lines().next().unwrap();
    assert!(first.starts_with("EDGE_SE3:QUAT 0 1 "), "{first}");
    let mut p2 = CubeParams::new(2, 3, 7);
    p2.p_lc = 0.5;
    p2.orientation = Orientation::Random;
    let bytes2 = g2o_bytes(&p2);
    let h = (fnv1a(&bytes), fnv1a(&bytes2));
    assert_eq!(h, PINNED, "hashes changed: {h:#x?}");
}

const PINNED: (u64, u64) = (0xe2fc_b2c6_68ee_ce18, 0xc132_5be7_effe_df43);

#[test]
fn edge_counts() {
    for d in [2usize, 3] {
        for s in [2usize, 3, 5] {
            let n = s.pow(d as u32);
            let neighbours = d * s.pow(d as u32 - 1) * (s - 1);
            let mut p = CubeParams::new(d, s, 1);
            p.p_lc = 0.0;
            let c = cube(&p);
            assert_eq!(c.n, n);
            assert_eq!(c.edges.len(), n - 1);
            assert_eq!(c.odometry, n - 1);
            for (k, e) in c.edges.iter().enumerate() {
                assert_eq!((e.i as usize, e.j as usize), (k, k + 1));
            }
            p.p_lc = 1.0;
            let c = cube(&p);
            assert_eq!(c.edges.len(), neighbours, "d={d} s={s}");
            // Every edge joins lattice neighbours; no pair twice; loop closures are i < j, j > i+1.
            let mut seen = std::collections::HashSet::new();
            for (k, e) in c.edges.iter().enumerate() {
                let (a, b) = (&c.truth[e.i as usize].t, &c.truth[e.j as usize].t);
                let dist: f64 = (0..d).map(|q| (a[q] - b[q]).abs()).sum();
                assert_eq!(dist, 1.0);
                assert!(seen.insert((e.i, e.j)));
                if k >= c.odometry {
                    assert!(e.j > e.i + 1);
                }
            }
        }
    }
    // p_lc = 0.5 on the default-size cube: the loop-closure count is Binomial(candidates, 0.5).
    let mut p = CubeParams::new(3, 10, 3);
    p.p_lc = 0.5;
    let c = cube(&p);
    let candidates = 3 * 100 * 9 - 999;
    let lc = (c.edges.len() - c.odometry) as f64;
    let mean = 0.5 * candidates as f64;
    let sd = (0.25 * candidates as f64).sqrt();
    assert!((lc - mean).abs() < 5.0 * sd, "{lc} vs {mean}");
}

#[test]
fn noise_free_measurements_are_exact() {
    for d in [2, 3] {
        for orientation in [Orientation::Heading, Orientation::Random] {
            let mut p = CubeParams::new(d, 3, 9);
            p.noisy = false;
            p.p_lc = 1.0;
            p.orientation = orientation;
            let c = cube(&p);
            for e in &c.edges {
                let (xi, xj) = (&c.truth[e.i as usize], &c.truth[e.j as usize]);
                let rij = mat_tmul(d, &xi.r, &xj.r);
                let mut diff = [0.0; 3];
                for k in 0..d {
                    diff[k] = xj.t[k] - xi.t[k];
                }
                let tij = mat_tvec(d, &xi.r, &diff);
                for k in 0..d * d {
                    assert!((rij[k] - e.rotation(d)[k]).abs() < 1e-15);
                }
                for k in 0..d {
                    assert!((tij[k] - e.t[k]).abs() < 1e-15);
                }
                // Lattice neighbours are one unit apart.
                let norm: f64 = (0..d).map(|k| e.t[k] * e.t[k]).sum::<f64>().sqrt();
                assert!((norm - 1.0).abs() < 1e-14);
            }
            for x in &c.truth {
                assert!(sesync_core::graph::rotation_error(d, &x.r) < 1e-14);
            }
        }
    }
}

#[test]
fn angular_sd_formula_matches_paper() {
    // Section 6.1: kappa = 16.67 corresponds to an RMS angular error of 10 degrees.
    let sd = langevin_angular_sd(16.67).to_degrees();
    assert!((sd - 10.0).abs() < 0.01, "{sd}");
    // Appendix A: kappa = 150 gives 3.31 degrees; (63) within 1% above 12.87, 0.1% above 125.3.
    assert!((langevin_angular_sd(150.0).to_degrees() - 3.31).abs() < 0.005);
    for (kappa, tol) in [(12.87, 0.01), (125.3, 0.001), (1e4, 1e-4)] {
        let asym = 1.0 / (2.0f64 * kappa).sqrt();
        let rel = (langevin_angular_sd(kappa) - asym).abs() / asym;
        assert!(rel < tol * 1.02, "kappa {kappa}: {rel}");
    }
    // kappa = 0: uniform angle on [-pi, pi): SD = pi / sqrt(3).
    assert!((langevin_angular_sd(0.0) - std::f64::consts::PI / 3f64.sqrt()).abs() < 1e-9);
}

#[test]
fn langevin_samples_have_the_predicted_spread() {
    let mut rng = SplitMix64::new(2024);
    let samples = 100_000;
    for d in [2usize, 3] {
        for kappa in [0.25, 2.0, 16.67, 500.0, 1e7] {
            let mut sum_sq = 0.0;
            let mut axis_sum = [0.0; 3];
            let mut axis_outer = [[0.0; 3]; 3];
            for _ in 0..samples {
                let r = sample_langevin(&mut rng, d, kappa);
                assert!(sesync_core::graph::rotation_error(d, &r) < 1e-12);
                let th = angle(d, &r);
                sum_sq += th * th;
                if d == 3 {
                    let v = [r[5] - r[7], r[6] - r[2], r[1] - r[3]];
                    let nv = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                    if nv > 1e-9 {
                        for a in 0..3 {
                            axis_sum[a] += v[a] / nv;
                            for b in 0..3 {
                                axis_outer[a][b] += v[a] * v[b] / (nv * nv);
                            }
                        }
                    }
                }
            }
            let rms = (sum_sq / samples as f64).sqrt();
            let expect = langevin_angular_sd(kappa);
            let rel = (rms - expect).abs() / expect;
            assert!(rel < 0.01, "d={d} kappa={kappa}: rms {rms} vs {expect}");
            if d == 3 {
                // Isotropic axis: mean 0, second moment I/3.
                for a in 0..3 {
                    assert!((axis_sum[a] / samples as f64).abs() < 0.01);
                    for b in 0..3 {
                        let target = if a == b { 1.0 / 3.0 } else { 0.0 };
                        assert!((axis_outer[a][b] / samples as f64 - target).abs() < 0.01);
                    }
                }
            }
        }
    }
}

#[test]
fn von_mises_first_moment() {
    // E[cos theta] = I1(lambda) / I0(lambda), by quadrature of (58).
    let mut rng = SplitMix64::new(77);
    for lambda in [0.0, 1e-9, 0.3, 3.0, 33.0] {
        let steps = 20_000;
        let h = std::f64::consts::PI / steps as f64;
        let (mut num, mut den) = (0.0, 0.0);
        for k in 0..=steps {
            let th = k as f64 * h;
            let w = if k == 0 || k == steps { 0.5 } else { 1.0 };
            let f = (lambda * (th.cos() - 1.0)).exp();
            num += w * th.cos() * f;
            den += w * f;
        }
        let expect = num / den;
        let samples = 200_000;
        let mut sum = 0.0;
        let mut sum_sin = 0.0;
        for _ in 0..samples {
            let th = sample_von_mises(&mut rng, lambda);
            assert!((-std::f64::consts::PI..=std::f64::consts::PI).contains(&th));
            sum += th.cos();
            sum_sin += th.sin();
        }
        let mean = sum / samples as f64;
        assert!(
            (mean - expect).abs() < 0.006,
            "lambda {lambda}: {mean} vs {expect}"
        );
        assert!((sum_sin / samples as f64).abs() < 0.006);
    }
}

#[test]
fn gaussian_and_uniform_moments() {
    let mut rng = SplitMix64::new(3);
    let n = 200_000;
    let (mut s1, mut s2, mut s4) = (0.0, 0.0, 0.0);
    for _ in 0..n {
        let g = rng.gaussian();
        s1 += g;
        s2 += g * g;
        s4 += g * g * g * g;
    }
    let n_f = n as f64;
    assert!((s1 / n_f).abs() < 0.01);
    assert!((s2 / n_f - 1.0).abs() < 0.01);
    assert!((s4 / n_f - 3.0).abs() < 0.06);
    let mut u_sum = 0.0;
    for _ in 0..n {
        let u = rng.uniform();
        assert!((0.0..1.0).contains(&u));
        let v = rng.uniform_open();
        assert!(v > 0.0 && v < 1.0);
        u_sum += u;
    }
    assert!((u_sum / n_f - 0.5).abs() < 0.003);
}

#[test]
fn cube_noise_statistics() {
    for d in [2usize, 3] {
        let mut p = CubeParams::new(d, if d == 3 { 10 } else { 30 }, 11);
        p.orientation = Orientation::Random;
        p.p_lc = 0.5;
        let c = cube(&p);
        let mut exact = p.clone();
        exact.noisy = false;
        let e0 = cube(&exact);
        // Same topology and truth whatever the noise.
        assert_eq!(c.truth, e0.truth);
        assert_eq!(c.edges.len(), e0.edges.len());
        let (mut ang_sq, mut tr_sq) = (0.0, 0.0);
        for (e, x) in c.edges.iter().zip(&e0.edges) {
            assert_eq!((e.i, e.j), (x.i, x.j));
            let noise = mat_tmul(d, &x.rotation(d), &e.rotation(d));
            let th = angle(d, &noise);
            ang_sq += th * th;
            for k in 0..d {
                tr_sq += (e.t[k] - x.t[k]).powi(2);
            }
            assert_eq!((e.kappa, e.tau), (p.kappa, p.tau));
        }
        let m = c.edges.len() as f64;
        let rms = (ang_sq / m).sqrt();
        let expect = langevin_angular_sd(p.kappa);
        assert!((rms - expect).abs() / expect < 0.08, "{rms} vs {expect}");
        // E ||eps||^2 = d / tau.
        let ms = tr_sq / m;
        let expect_t = d as f64 / p.tau;
        assert!((ms - expect_t).abs() / expect_t < 0.1, "{ms} vs {expect_t}");
    }
}

fn parse_nums(fields: &[&str]) -> Vec<f64> {
    fields.iter().map(|s| s.parse::<f64>().unwrap()).collect()
}

/// tr(inv(S)) for a small SPD matrix by Gauss-Jordan.
fn trace_inv(mut a: Vec<Vec<f64>>) -> f64 {
    let n = a.len();
    let mut inv: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
        .collect();
    for c in 0..n {
        let p = a[c][c];
        for k in 0..n {
            a[c][k] /= p;
            inv[c][k] /= p;
        }
        for r in 0..n {
            if r != c {
                let f = a[r][c];
                for k in 0..n {
                    a[r][k] -= f * a[c][k];
                    inv[r][k] -= f * inv[c][k];
                }
            }
        }
    }
    (0..n).map(|i| inv[i][i]).sum()
}

fn close_ulps(a: f64, b: f64, ulps: f64) -> bool {
    (a - b).abs() <= ulps * f64::EPSILON * a.abs().max(b.abs())
}

#[test]
fn information_matrices_give_back_kappa_and_tau() {
    for d in [2usize, 3] {
        for (kappa, tau) in [
            (16.67, 75.0),
            (0.1, 3.0),
            (1234.5678, 0.01),
            (1.0 / 3.0, 1e6),
        ] {
            let mut p = CubeParams::new(d, 3, 5);
            p.p_lc = 1.0;
            p.kappa = kappa;
            p.tau = tau;
            let c = cube(&p);
            let mut out = Vec::new();
            write_g2o(&mut out, d, &c.edges, Some(&c.truth)).unwrap();
            let text = String::from_utf8(out).unwrap();
            let mut n_edges = 0;
            let mut n_vertices = 0;
            for line in text.lines() {
                let f: Vec<&str> = line.split_ascii_whitespace().collect();
                match (d, f[0]) {
                    (2, "EDGE_SE2") => {
                        assert_eq!(f.len(), 12);
                        let e = &c.edges[n_edges];
                        assert_eq!(
                            (f[1].parse::<u32>().unwrap(), f[2].parse().unwrap()),
                            (e.i, e.j)
                        );
                        let v = parse_nums(&f[3..]);
                        // Round-trip printing: measurement numbers come back bit for bit.
                        assert_eq!((v[0], v[1]), (e.t[0], e.t[1]));
                        let r = rotation_2d(v[2]);
                        for k in 0..4 {
                            assert!((r[k] - e.rotation(2)[k]).abs() < 1e-15);
                        }
                        let info = &v[3..];
                        assert_eq!(info, &[tau, 0.0, 0.0, tau, 0.0, kappa]);
                        let kappa_back = info[5];
                        let tau_back =
                            2.0 / trace_inv(vec![vec![info[0], info[1]], vec![info[1], info[3]]]);
                        assert_eq!(kappa_back, kappa);
                        assert!(close_ulps(tau_back, tau, 2.0), "{tau_back} vs {tau}");
                        n_edges += 1;
                    }
                    (3, "EDGE_SE3:QUAT") => {
                        assert_eq!(f.len(), 3 + 7 + 21);
                        let e = &c.edges[n_edges];
                        let v = parse_nums(&f[3..]);
                        assert_eq!(&v[..3], &e.t[..3]);
                        let qn: f64 = v[3..7].iter().map(|x| x * x).sum();
                        assert!((qn - 1.0).abs() < 1e-15);
                        let mut full = [[0.0; 6]; 6];
                        let mut it = v[7..].iter();
                        for r in 0..6 {
                            for cc in r..6 {
                                let x = *it.next().unwrap();
                                full[r][cc] = x;
                                full[cc][r] = x;
                            }
                        }
                        let block = |o: usize| -> Vec<Vec<f64>> {
                            (0..3)
                                .map(|r| (0..3).map(|cc| full[o + r][o + cc]).collect())
                                .collect()
                        };
                        for r in 0..6 {
                            for cc in 0..6 {
                                let want = match (r == cc, r < 3) {
                                    (true, true) => tau,
                                    (true, false) => 2.0 * kappa,
                                    _ => 0.0,
                                };
                                assert_eq!(full[r][cc], want);
                            }
                        }
                        let tau_back = 3.0 / trace_inv(block(0));
                        let kappa_back = 3.0 / (2.0 * trace_inv(block(3)));
                        assert!(close_ulps(tau_back, tau, 2.0), "{tau_back} vs {tau}");
                        assert!(
                            close_ulps(kappa_back, kappa, 2.0),
                            "{kappa_back} vs {kappa}"
                        );
                        n_edges += 1;
                    }
                    (2, "VERTEX_SE2") => {
                        assert_eq!(f.len(), 5);
                        n_vertices += 1;
                    }
                    (3, "VERTEX_SE3:QUAT") => {
                        assert_eq!(f.len(), 9);
                        n_vertices += 1;
                    }
                    other => panic!("unexpected line {other:?}: {line}"),
                }
            }
            assert_eq!(n_edges, c.edges.len());
            assert_eq!(n_vertices, c.n);
        }
    }
}

/// The project's own g2o reader takes the generator's output back to the same graph.
#[test]
fn core_reader_round_trip() {
    for d in [2usize, 3] {
        let mut p = CubeParams::new(d, 4, 8);
        p.p_lc = 0.4;
        p.orientation = Orientation::Random;
        let c = cube(&p);
        let mut out = Vec::new();
        write_g2o(&mut out, d, &c.edges, Some(&c.truth)).unwrap();
        let mut edges = vec![Edge::ZERO; c.edges.len()];
        let mut ids = vec![0u64; c.n];
        let mut poses: Vec<Option<Pose>> = vec![None; c.n];
        let mut table = vec![0u32; sesync_core::graph::id_table_len(c.n)];
        let mut storage = GraphStorage::new(&mut edges, &mut ids, &mut poses, &mut table).unwrap();
        let mut buf = [0u8; 1024];
        sesync_core::g2o::read_g2o(
            &out[..],
            &mut buf,
            &mut storage,
            &sesync_core::g2o::ReadOptions::default(),
        )
        .unwrap();
        let g: Graph<'_> = storage.finish().unwrap();
        assert_eq!((g.d(), g.n(), g.m()), (d, c.n, c.edges.len()));
        for (a, b) in g.edges().iter().zip(&c.edges) {
            assert_eq!((a.i, a.j), (b.i, b.j));
            assert!(close_ulps(a.kappa, b.kappa, 4.0), "{} {}", a.kappa, b.kappa);
            assert!(close_ulps(a.tau, b.tau, 4.0), "{} {}", a.tau, b.tau);
            for k in 0..d * d {
                assert!((a.rotation(d)[k] - b.rotation(d)[k]).abs() < 1e-14);
            }
            assert_eq!(&a.t[..d], &b.t[..d]);
        }
        for k in 0..c.n {
            let x = g.initial_pose(k).unwrap();
            for q in 0..d * d {
                assert!((x.rotation(d)[q] - c.truth[k].r[q]).abs() < 1e-14);
            }
            assert_eq!(&x.t[..d], &c.truth[k].t[..d]);
        }
    }
}
