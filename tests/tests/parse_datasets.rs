//! Every benchmark file parses; sizes match `reference.tsv`; weights and rotations of sample edges
//! match values computed independently here with dense nalgebra inverses.

use std::fs;
use std::path::Path;

use nalgebra::{Matrix2, Matrix3, Matrix6, Quaternion, Rotation2, UnitQuaternion};
use sesync_core::Graph;
use sesync_std::{read_graph, read_graph_from_bytes, write_g2o_to, ReadOptions};
use sesync_tests::datasets_dir;

/// One row of `reference.tsv`.
struct Reference {
    file: String,
    d: usize,
    poses: usize,
    edges: usize,
}

fn references(dir: &Path) -> Vec<Reference> {
    let text = fs::read_to_string(dir.join("reference.tsv")).expect("reference.tsv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split('\t').collect();
    assert_eq!(header[..4], ["file", "d", "poses", "edges"]);
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            Reference {
                file: f[0].to_string(),
                d: f[1].parse().unwrap(),
                poses: f[2].parse().unwrap(),
                edges: f[3].parse().unwrap(),
            }
        })
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Weights from one raw edge line, by dense inverses (the SE-Sync convention of the README).
fn reference_weights(d: usize, f: &[f64]) -> (f64, f64) {
    if d == 2 {
        // f: dx dy dtheta I11 I12 I13 I22 I23 I33
        let t = Matrix2::new(f[3], f[4], f[4], f[6]);
        let tau = 2.0 / t.try_inverse().expect("invertible").trace();
        (f[8], tau)
    } else {
        // f: tx ty tz qx qy qz qw + 21 upper-triangular entries
        let mut m = Matrix6::zeros();
        let mut k = 7;
        for r in 0..6 {
            for c in r..6 {
                m[(r, c)] = f[k];
                m[(c, r)] = f[k];
                k += 1;
            }
        }
        assert!(m.cholesky().is_some(), "reference file has an SPD matrix");
        let t: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
        let r: Matrix3<f64> = m.fixed_view::<3, 3>(3, 3).into_owned();
        let tau = 3.0 / t.try_inverse().expect("invertible").trace();
        let kappa = 3.0 / (2.0 * r.try_inverse().expect("invertible").trace());
        (kappa, tau)
    }
}

/// Compare edge `k` of `g` with the k-th edge line of the file, all fields recomputed here.
fn check_edge(g: &Graph<'_>, k: usize, line: &str) {
    let tok: Vec<&str> = line.split_whitespace().collect();
    let d = g.d();
    let e = &g.edges()[k];
    assert_eq!(g.id(e.i as usize), tok[1].parse::<u64>().unwrap(), "{line}");
    assert_eq!(g.id(e.j as usize), tok[2].parse::<u64>().unwrap(), "{line}");
    let f: Vec<f64> = tok[3..].iter().map(|s| s.parse().unwrap()).collect();
    assert_eq!(e.t[..d], f[..d], "translation of {line}");
    let (kappa, tau) = reference_weights(d, &f);
    assert!(
        rel(e.kappa, kappa) < 1e-12,
        "kappa {} vs {kappa}: {line}",
        e.kappa
    );
    assert!(rel(e.tau, tau) < 1e-12, "tau {} vs {tau}: {line}", e.tau);
    if d == 2 {
        let r = Rotation2::new(f[2]);
        for a in 0..2 {
            for b in 0..2 {
                assert!(
                    (e.rotation(2)[b * 2 + a] - r.matrix()[(a, b)]).abs() < 1e-15,
                    "{line}"
                );
            }
        }
    } else {
        let q = UnitQuaternion::from_quaternion(Quaternion::new(f[6], f[3], f[4], f[5]));
        let r = q.to_rotation_matrix();
        for a in 0..3 {
            for b in 0..3 {
                assert!(
                    (e.rotation(3)[b * 3 + a] - r.matrix()[(a, b)]).abs() < 1e-14,
                    "{line}"
                );
            }
        }
    }
}

#[test]
fn every_dataset_parses_with_reference_sizes_and_weights() {
    let Some(dir) = datasets_dir() else {
        return;
    };
    let refs = references(&dir);
    assert_eq!(refs.len(), 12);
    let mut files: Vec<String> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".g2o"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    for name in &files {
        let r = refs
            .iter()
            .find(|r| &r.file == name)
            .unwrap_or_else(|| panic!("{name} is not in reference.tsv"));
        let path = dir.join(name);
        let loaded = read_graph(&path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        let g = loaded.graph();
        assert_eq!((g.d(), g.n(), g.m()), (r.d, r.poses, r.edges), "{name}");
        let s = loaded.summary();
        assert_eq!(s.edges, r.edges, "{name}");
        assert_eq!(s.skipped, 0, "{name}");
        let text = fs::read_to_string(&path).unwrap();
        let edge_lines: Vec<&str> = text.lines().filter(|l| l.starts_with("EDGE")).collect();
        assert_eq!(edge_lines.len(), r.edges, "{name}");
        let vertex_lines = text.lines().filter(|l| l.starts_with("VERTEX")).count();
        assert_eq!(s.vertices, vertex_lines, "{name}");
        assert_eq!(loaded.has_initial_guess(), vertex_lines > 0, "{name}");
        if name == "kitti_00.g2o" {
            assert_eq!(s.blank, 2, "kitti_00 has two blank lines");
        }
        // Ids are sorted and dense indices follow them.
        assert!((1..g.n()).all(|k| g.id(k - 1) < g.id(k)), "{name}");
        let m = g.m();
        let mut sample = vec![0, 1, m / 3, m / 2, m - 1];
        // CSAIL's translational information is not diagonal: check the first such edge too.
        if let Some(k) = edge_lines.iter().position(|l| {
            let t: Vec<&str> = l.split_whitespace().collect();
            t[0] == "EDGE_SE2" && t[7].parse::<f64>().unwrap() != 0.0
        }) {
            sample.push(k);
        }
        for k in sample {
            check_edge(&g, k, edge_lines[k]);
        }
    }
}

#[test]
fn csail_first_edge_by_hand() {
    let Some(dir) = datasets_dir() else {
        return;
    };
    let loaded = read_graph(dir.join("CSAIL.g2o"), &ReadOptions::default()).unwrap();
    let e = loaded.graph().edges()[0];
    // EDGE_SE2 0 1 0.082760 0.003050 0.284020 3533.219465 13825.498244 0 54832.844537 0 6065.357771
    let (i11, i12, i22) = (3533.219465, 13825.498244, 54832.844537);
    let inv = Matrix2::new(i11, i12, i12, i22).try_inverse().unwrap();
    let tau = 2.0 / (inv[(0, 0)] + inv[(1, 1)]);
    // Closed form: tau = 2 det / (I11 + I22).
    let closed = 2.0 * (i11 * i22 - i12 * i12) / (i11 + i22);
    assert!(rel(tau, closed) < 1e-12);
    assert!(rel(e.tau, tau) < 1e-12, "{} vs {tau}", e.tau);
    assert_eq!(e.kappa, 6065.357771);
    assert_eq!(e.t[..2], [0.082760, 0.003050]);
}

#[test]
fn datasets_survive_a_write_read_round_trip() {
    let Some(dir) = datasets_dir() else {
        return;
    };
    for name in [
        "MIT.g2o",
        "pose3example.g2o",
        "smallGrid3D.g2o",
        "kitti_00.g2o",
    ] {
        let a = read_graph(dir.join(name), &ReadOptions::default()).unwrap();
        let ga = a.graph();
        let mut out = Vec::new();
        write_g2o_to(&mut out, &ga, None, true).unwrap();
        let b = read_graph_from_bytes(&out, &ReadOptions::default()).unwrap();
        let gb = b.graph();
        assert_eq!((ga.d(), ga.n(), ga.m()), (gb.d(), gb.n(), gb.m()), "{name}");
        assert_eq!(a.has_initial_guess(), b.has_initial_guess(), "{name}");
        for (x, y) in ga.edges().iter().zip(gb.edges()) {
            assert_eq!((x.i, x.j, x.t), (y.i, y.j, y.t), "{name}");
            assert!(rel(y.kappa, x.kappa) < 1e-14, "{name}");
            assert!(rel(y.tau, x.tau) < 1e-14, "{name}");
            let d = ga.d();
            for (p, q) in x.rotation(d).iter().zip(&y.rotation(d)) {
                assert!((p - q).abs() < 1e-14, "{name}");
            }
        }
        for k in 0..ga.n() {
            assert_eq!(ga.id(k), gb.id(k));
            match (ga.initial_pose(k), gb.initial_pose(k)) {
                (Some(p), Some(q)) => assert_eq!(p.t, q.t, "{name}"),
                (None, None) => {}
                other => panic!("{name}: initial guesses differ at {k}: {other:?}"),
            }
        }
    }
}
