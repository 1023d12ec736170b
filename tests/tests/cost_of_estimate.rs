//! The reported cost is the returned estimate's: Problem 1 evaluated here, independently of the
//! solver (its own g2o parsing, its own weights from the information matrices as the datasets
//! README defines them, its own compensated sum), on the estimate as written to g2o (`-o`), equals
//! `cost` to 1e-12 relative on every dataset and fixture.

#![allow(clippy::needless_range_loop)]

use std::collections::HashMap;
use std::path::Path;

use sesync_core::solver::Options;
use sesync_std::solve::solve_graph;
use sesync_std::{read_graph, write_g2o_to, ReadOptions};

/// A pose: rotation (row-major d x d) and translation.
#[derive(Clone, Copy)]
struct P {
    r: [[f64; 3]; 3],
    t: [f64; 3],
}

fn quat_to_r(x: f64, y: f64, z: f64, w: f64) -> [[f64; 3]; 3] {
    let s = (x * x + y * y + z * z + w * w).sqrt();
    let (x, y, z, w) = (x / s, y / s, z / s, w / s);
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

fn angle_to_r(th: f64) -> [[f64; 3]; 3] {
    let (s, c) = th.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

fn nums(fields: &[&str]) -> Vec<f64> {
    fields.iter().map(|f| f.parse::<f64>().unwrap()).collect()
}

/// Inverse of a symmetric 2x2 or 3x3 matrix's trace (tr(M^-1)), by the adjugate.
fn trace_inverse(m: &[[f64; 3]; 3], d: usize) -> f64 {
    if d == 2 {
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        (m[0][0] + m[1][1]) / det
    } else {
        let c = |i: usize, j: usize| {
            let (a, b) = ((i + 1) % 3, (i + 2) % 3);
            let (p, q) = ((j + 1) % 3, (j + 2) % 3);
            m[a][p] * m[b][q] - m[a][q] * m[b][p]
        };
        let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
        (c(0, 0) + c(1, 1) + c(2, 2)) / det
    }
}

/// The upper-triangle entries of an n x n information matrix, as a full matrix.
fn upper(vals: &[f64], n: usize) -> Vec<Vec<f64>> {
    let mut m = vec![vec![0.0; n]; n];
    let mut k = 0;
    for i in 0..n {
        for j in i..n {
            m[i][j] = vals[k];
            m[j][i] = vals[k];
            k += 1;
        }
    }
    m
}

fn block(m: &[Vec<f64>], off: usize, d: usize) -> [[f64; 3]; 3] {
    let mut b = [[0.0; 3]; 3];
    for i in 0..d {
        for j in 0..d {
            b[i][j] = m[off + i][off + j];
        }
    }
    b
}

/// sum over edges of kappa ||R_j - R_i R_ij||_F^2 + tau ||t_j - t_i - R_i t_ij||^2, Kahan-summed.
fn problem_1(graph_file: &str, estimate: &str) -> f64 {
    let mut poses: HashMap<u64, P> = HashMap::new();
    for line in estimate.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f.first() {
            Some(&"VERTEX_SE2") => {
                let v = nums(&f[2..5]);
                poses.insert(
                    f[1].parse().unwrap(),
                    P {
                        r: angle_to_r(v[2]),
                        t: [v[0], v[1], 0.0],
                    },
                );
            }
            Some(&"VERTEX_SE3:QUAT") => {
                let v = nums(&f[2..9]);
                let r = quat_to_r(v[3], v[4], v[5], v[6]);
                poses.insert(
                    f[1].parse().unwrap(),
                    P {
                        r,
                        t: [v[0], v[1], v[2]],
                    },
                );
            }
            _ => {}
        }
    }
    let (mut sum, mut comp) = (0.0f64, 0.0f64);
    for line in graph_file.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        let (d, meas, rij, kappa, tau) = match f.first() {
            Some(&"EDGE_SE2") => {
                let v = nums(&f[3..]);
                let info = upper(&v[3..9], 3);
                let tau = 2.0 / trace_inverse(&block(&info, 0, 2), 2);
                (2, [v[0], v[1], 0.0], angle_to_r(v[2]), info[2][2], tau)
            }
            Some(&"EDGE_SE3:QUAT") => {
                let v = nums(&f[3..]);
                let info = upper(&v[7..28], 6);
                let tau = 3.0 / trace_inverse(&block(&info, 0, 3), 3);
                let kappa = 3.0 / (2.0 * trace_inverse(&block(&info, 3, 3), 3));
                (
                    3,
                    [v[0], v[1], v[2]],
                    quat_to_r(v[3], v[4], v[5], v[6]),
                    kappa,
                    tau,
                )
            }
            _ => continue,
        };
        let (pi, pj) = (poses[&f[1].parse().unwrap()], poses[&f[2].parse().unwrap()]);
        let (mut rot, mut tr) = (0.0, 0.0);
        for a in 0..d {
            for b in 0..d {
                let ririj: f64 = (0..d).map(|c| pi.r[a][c] * rij[c][b]).sum();
                rot += (pj.r[a][b] - ririj).powi(2);
            }
            let rit: f64 = (0..d).map(|c| pi.r[a][c] * meas[c]).sum();
            tr += (pj.t[a] - pi.t[a] - rit).powi(2);
        }
        let y = kappa * rot + tau * tr - comp;
        let s = sum + y;
        comp = (s - sum) - y;
        sum = s;
    }
    sum
}

fn check(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let loaded = read_graph(path, &ReadOptions::default()).unwrap();
    let g = loaded.graph();
    let sol = solve_graph(&g, &Options::default()).unwrap();
    let mut out = Vec::new();
    write_g2o_to(&mut out, &g, Some(&sol.poses), false).unwrap();
    let ours = problem_1(&text, &String::from_utf8(out).unwrap());
    let cost = sol.report.cost;
    let rel = (ours - cost).abs() / cost.abs().max(1e-300);
    println!(
        "{:<24} cost {cost:.12e} independent {ours:.12e} rel {rel:.1e}",
        path.display()
    );
    assert!(
        rel <= 1e-12,
        "{}: cost {cost} vs Problem 1 of the estimate {ours}",
        path.display()
    );
}

#[test]
fn the_reported_cost_is_problem_1_of_the_returned_estimate() {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures");
    for name in [
        "cube3d_s4.g2o",
        "grid2d_s8.g2o",
        "cube3d_s6.g2o",
        "grid2d_s23.g2o",
    ] {
        check(&fixtures.join(name));
    }
    let Some(dir) = sesync_tests::datasets_dir() else {
        return;
    };
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "g2o"))
        .collect();
    files.sort();
    assert_eq!(files.len(), 12, "the twelve datasets");
    for f in files {
        check(&f);
    }
}
