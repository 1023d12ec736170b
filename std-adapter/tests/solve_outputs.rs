//! Runs the real `sesync` binary on the bundled fixtures and checks what it writes: the summary and
//! JSON, the g2o and TUM outputs parsed back, the SVG's elements, progress on stderr only, the
//! plan in `info`, and the Matrix Market files of `export` against the core's products.

#![allow(clippy::needless_range_loop)] // index loops read as the matrix algebra they check

mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use sesync_core::matrices::{build_pattern, connection_laplacian_product, fill_translational};
use sesync_core::matrices::{objective, Kind, PIN};
use sesync_core::Arena;
use sesync_std::{read_graph, ReadOptions};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../fixtures")
        .join(name)
}

/// A fresh directory for `test`, removed when it passes.
fn temp_dir(test: &str) -> common::TempDir {
    common::TempDir::new("sesync-out", test)
}

/// Run `sesync` with `args` and extra environment variables; progress is off unless asked for.
fn run(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_sesync"));
    cmd.args(args).env_remove("SESYNC_PROGRESS");
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().unwrap()
}

fn ok(out: &Output) -> String {
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn summary_is_human_and_json_keeps_every_key() {
    let f = fixture("grid2d_s8.g2o");
    let text = ok(&run(&["solve", p(&f)], &[]));
    for want in [
        "status:       globally optimal (certified within the gap tolerance)",
        "cost:         19.97894",
        "lower bound:  ",
        "gap:          ",
        "rank:         2 (solution rank 2)",
        "iterations:   1 staircase level, ",
        "time:         ",
        "optimize ",
        "verify ",
    ] {
        assert!(text.contains(want), "missing {want:?} in\n{text}");
    }
    let v: serde_json::Value = serde_json::from_str(&ok(&run(&["solve", p(&f), "--json"], &[])))
        .expect("--json prints one JSON object");
    for key in [
        "status",
        "certified",
        "sdp_certified",
        "d",
        "poses",
        "edges",
        "components",
        "cost",
        "sdp_value",
        "lower_bound",
        "gap",
        "suboptimality",
        "proven_eta",
        "rounding_floor",
        "rigorous_lower_bound",
        "rigorous_certified",
        "rank",
        "solution_rank",
        "staircase_levels",
        "rtr_iterations",
        "rejected_steps",
        "hvps",
        "cg_iterations",
        "eig_iterations",
        "certificate_factorizations",
        "rigorous_factorizations",
        "polish_rounds",
        "workspace_bytes",
        "workspace_high_water_bytes",
        "nnz_l",
        "time_s",
        "timings",
        "per_component",
    ] {
        assert!(v.get(key).is_some(), "--json lost {key}: {v}");
    }
    assert_eq!(v["status"], "globally_optimal");
}

/// The TUM file as id -> [tx ty tz qx qy qz qw].
fn read_tum(path: &Path) -> Vec<(u64, [f64; 7])> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            assert_eq!(f.len(), 8, "{l}");
            let mut v = [0.0; 7];
            for (x, s) in v.iter_mut().zip(&f[1..]) {
                *x = s.parse().unwrap();
            }
            (f[0].parse().unwrap(), v)
        })
        .collect()
}

/// `-q -o --tum`: nothing on stdout or stderr; the g2o file holds the estimate with the original
/// ids and the input edges, at the reported cost; the TUM file holds the same poses.
#[test]
fn quiet_run_writes_g2o_and_tum_that_read_back() {
    let dir = temp_dir("g2o-tum");
    for (name, d) in [("grid2d_s8.g2o", 2), ("cube3d_s4.g2o", 3)] {
        let f = fixture(name);
        let (g2o, tum) = (dir.join("o.g2o"), dir.join("o.txt"));
        let out = run(
            &["solve", p(&f), "-q", "-o", p(&g2o), "--tum", p(&tum)],
            &[],
        );
        assert!(ok(&out).is_empty() && out.stderr.is_empty(), "{out:?}");
        let cost: f64 = {
            let v: serde_json::Value =
                serde_json::from_str(&ok(&run(&["solve", p(&f), "--json"], &[]))).unwrap();
            v["cost"].as_f64().unwrap()
        };

        let input = read_graph(&f, &ReadOptions::default()).unwrap();
        let written = read_graph(&g2o, &ReadOptions::default()).unwrap();
        let (gi, gw) = (input.graph(), written.graph());
        assert_eq!((gw.d(), gw.n(), gw.m()), (d, gi.n(), gi.m()), "{name}");
        assert!(written.has_initial_guess());
        let vertex_lines = std::fs::read_to_string(&g2o)
            .unwrap()
            .lines()
            .filter(|l| l.starts_with("VERTEX"))
            .count();
        assert_eq!(vertex_lines, gi.n());
        // The written poses are the estimate: objective (11) over the input edges = the cost.
        let by_id: HashMap<u64, sesync_core::Pose> = (0..gw.n())
            .map(|k| (gw.id(k), gw.initial_pose(k).unwrap()))
            .collect();
        let poses: Vec<_> = (0..gi.n()).map(|k| by_id[&gi.id(k)]).collect();
        let rot: Vec<f64> = poses
            .iter()
            .flat_map(|p| p.rotation(d)[..d * d].to_vec())
            .collect();
        let t: Vec<f64> = poses.iter().flat_map(|p| p.t[..d].to_vec()).collect();
        let f_written = objective(d, gi.edges(), &rot, &t);
        assert!(
            (f_written - cost).abs() <= 1e-6 * cost,
            "{name}: {f_written} vs {cost}"
        );

        let rows = read_tum(&tum);
        assert_eq!(rows.len(), gi.n());
        assert!(rows.windows(2).all(|w| w[0].0 < w[1].0), "ids increase");
        for (id, v) in &rows {
            let pose = &by_id[id];
            for a in 0..d {
                assert!((v[a] - pose.t[a]).abs() <= 1e-9 * (1.0 + pose.t[a].abs()));
            }
            let q = [v[3], v[4], v[5], v[6]];
            let norm: f64 = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!((norm - 1.0).abs() < 1e-12, "unit quaternion {q:?}");
            // R from q reproduces the pose's rotation.
            let r = rotation_of(q);
            for a in 0..d {
                for b in 0..d {
                    let want = pose.rotation(d)[b * d + a];
                    assert!((r[a][b] - want).abs() < 1e-9, "{id}: R[{a}][{b}]");
                }
            }
            if d == 2 {
                assert_eq!((v[2], q[0], q[1]), (0.0, 0.0, 0.0), "2D: z = 0, about z");
            }
        }
    }
}

/// The rotation matrix of a unit quaternion [x, y, z, w].
fn rotation_of([x, y, z, w]: [f64; 4]) -> [[f64; 3]; 3] {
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

/// Element counts of a well-formed SVG, and its text.
fn svg_elements(path: &Path) -> (HashMap<String, usize>, String) {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let mut counts = HashMap::new();
    let mut words = String::new();
    for node in doc.descendants() {
        if node.is_element() {
            *counts
                .entry(node.tag_name().name().to_string())
                .or_default() += 1;
        } else if let Some(t) = node.text() {
            words.push_str(t.trim());
            words.push('\n');
        }
    }
    (counts, words)
}

/// Elements drawn with this stroke colour.
fn strokes(svg: &Path, colour: &str) -> usize {
    std::fs::read_to_string(svg)
        .unwrap()
        .matches(&format!("stroke=\"{colour}\""))
        .count()
}

#[test]
fn plot_is_well_formed_svg_with_one_mark_per_pose() {
    let dir = temp_dir("plot");
    let f = fixture("grid2d_s16_lc03.g2o");
    let m = 320;
    let svg = dir.join("o.svg");
    ok(&run(&["solve", p(&f), "-q", "--plot", p(&svg)], &[]));
    let (counts, words) = svg_elements(&svg);
    assert_eq!(counts["circle"], 256, "{counts:?}");
    // Every edge is a line, plus axes, ticks and the legend's two samples.
    assert!(counts["polyline"] >= m + 2, "{counts:?}");
    assert!(words.contains("grid2d_s16_lc03.g2o: globally optimal, gap "));
    assert!(words.contains("odometry") && words.contains("loop closure"));
    let (odometry, closures) = (strokes(&svg, "#1F77B4"), strokes(&svg, "#D62728"));
    assert_eq!(strokes(&svg, "#969696"), 0, "no background asked for");
    // 255 consecutive-id edges (+1 legend sample each), the other 65 are loop closures.
    assert_eq!((odometry, closures), (256, 66));

    // The chordal initialization behind: one more (faded) line, no more marks.
    let args = [
        "solve",
        p(&f),
        "-q",
        "--plot",
        p(&svg),
        "--background",
        "chordal",
    ];
    ok(&run(&args, &[]));
    let (counts2, words2) = svg_elements(&svg);
    assert_eq!(counts2["circle"], 256);
    assert_eq!(
        strokes(&svg, "#969696"),
        2,
        "one faded line and its legend sample"
    );
    assert!(words2.contains("chordal initialization"));
    // The xz plane of a 2D graph: every mark at the same height (z = 0), spread along x.
    ok(&run(
        &["solve", p(&f), "-q", "--plot", p(&svg), "--plane", "xz"],
        &[],
    ));
    let text = std::fs::read_to_string(&svg).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let marks: Vec<(&str, &str)> = doc
        .descendants()
        .filter(|n| n.has_tag_name("circle"))
        .map(|n| (n.attribute("cx").unwrap(), n.attribute("cy").unwrap()))
        .collect();
    assert_eq!(marks.len(), 256);
    assert!(marks.iter().all(|m| m.1 == marks[0].1), "z = 0 everywhere");
    assert!(marks.iter().any(|m| m.0 != marks[0].0));
    // A file without VERTEX lines has no initial guess to draw: one line, status 2.
    let out = run(
        &["solve", p(&f), "--plot", p(&svg), "--background", "initial"],
        &[],
    );
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(String::from_utf8(out.stderr).unwrap().lines().count(), 1);
}

/// Progress goes to stderr only, and never with -q; forced on with SESYNC_PROGRESS=always.
#[test]
fn progress_on_stderr_never_on_stdout() {
    let f = fixture("cube3d_s4.g2o");
    let forced = [
        ("SESYNC_PROGRESS", "always"),
        ("SESYNC_PROGRESS_DELAY_MS", "0"),
    ];
    let out = run(&["solve", p(&f)], &forced);
    let stdout = ok(&out);
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(stderr.contains("planning and solving"), "{stderr:?}");
    assert!(stdout.starts_with(p(&f)) && !stdout.contains("planning and solving"));
    assert_eq!(stdout.lines().count(), 9, "{stdout}");
    // Quiet wins over the environment; without a terminal the default shows nothing.
    let out = run(&["solve", p(&f), "-q"], &forced);
    assert!(ok(&out).is_empty() && out.stderr.is_empty(), "{out:?}");
    let out = run(&["solve", p(&f)], &[]);
    ok(&out);
    assert!(out.stderr.is_empty(), "{out:?}");
}

#[test]
fn info_shows_the_plan_a_solve_allocates() {
    let f = fixture("cube3d_s4.g2o");
    let info: serde_json::Value =
        serde_json::from_str(&ok(&run(&["info", p(&f), "--json"], &[]))).unwrap();
    let solve: serde_json::Value =
        serde_json::from_str(&ok(&run(&["solve", p(&f), "--json"], &[]))).unwrap();
    // The fixture certifies at the first rank: a solve allocates that rank's plan, not r_max's.
    let first = info["plan_bytes"]["host_first_rank"].as_u64().unwrap();
    assert_eq!(first, solve["workspace_bytes"].as_u64().unwrap());
    let bytes = info["plan_bytes"]["host_defaults"].as_u64().unwrap();
    assert!(first < bytes, "{info}");
    let firmware = info["plan_bytes"]["firmware_defaults"].as_u64().unwrap();
    assert!(firmware > 0 && firmware != bytes, "{info}");
    // Firmware's is core's plan (analyses in the arena), as the firmware simulator allocates.
    let loaded = sesync_std::read_graph(&f, &sesync_std::ReadOptions::default()).unwrap();
    let g = loaded.graph();
    let fw = sesync_core::solver::Options::firmware(g.d());
    let core_plan = sesync_std::solve::plan_graph_as_firmware(&g, &fw).unwrap();
    assert_eq!(firmware, core_plan.bytes() as u64, "{info}");
    let text = ok(&run(&["info", p(&f)], &[]));
    assert!(
        text.contains(&format!(
            "workspace plan: {bytes} bytes (host defaults, r_max 10)"
        )),
        "{text}"
    );
    assert!(text.contains(&format!(
        "workspace plan: {firmware} bytes (firmware defaults, r_max 3)"
    )));
    assert!(text.contains(&format!(
        "workspace plan: {first} bytes (host first rank, r_max 3)"
    )));
}

/// A Matrix Market file as a dense matrix (symmetric files are expanded by sprs).
fn dense_mtx(path: &Path) -> Vec<Vec<f64>> {
    let t: sprs::TriMat<f64> = sprs::io::read_matrix_market(path).unwrap();
    let mut m = vec![vec![0.0; t.cols()]; t.rows()];
    for (v, (r, c)) in t.triplet_iter() {
        m[r][c] += *v;
    }
    m
}

fn matmul(a: &[Vec<f64>], b: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let (n, k, m) = (a.len(), b.len(), b[0].len());
    let mut c = vec![vec![0.0; m]; n];
    for i in 0..n {
        for l in 0..k {
            if a[i][l] != 0.0 {
                for j in 0..m {
                    c[i][j] += a[i][l] * b[l][j];
                }
            }
        }
    }
    c
}

fn transpose(a: &[Vec<f64>]) -> Vec<Vec<f64>> {
    (0..a[0].len())
        .map(|j| a.iter().map(|row| row[j]).collect())
        .collect()
}

fn max_abs_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// `export --matrices`: every file read back and checked against the core.
#[test]
fn export_writes_matrices_that_match_the_core() {
    let dir = temp_dir("export");
    for name in ["grid2d_s8.g2o", "cube3d_s4.g2o"] {
        let f = fixture(name);
        let mdir = dir.join(name);
        let text = ok(&run(&["export", p(&f), "--matrices", p(&mdir)], &[]));
        assert_eq!(text.lines().count(), 6, "{text}");
        let loaded = read_graph(&f, &ReadOptions::default()).unwrap();
        let g = loaded.graph();
        let (d, n, m, edges) = (g.d(), g.n(), g.m(), g.edges());

        // Connection Laplacian: Y L = the core's edge-by-edge product, for some Y (r x dn).
        let lap = dense_mtx(&mdir.join("connection_laplacian.mtx"));
        assert_eq!((lap.len(), lap[0].len()), (d * n, d * n));
        let r = 3;
        let y: Vec<f64> = (0..r * d * n)
            .map(|k| ((k * 37 + 11) % 17) as f64 / 8.0 - 1.0)
            .collect();
        let mut want = vec![0.0; y.len()];
        connection_laplacian_product(d, edges, &y, r, &mut want);
        for row in 0..r {
            for c in 0..d * n {
                let got: f64 = (0..d * n).map(|k| y[k * r + row] * lap[k][c]).sum();
                assert!((got - want[c * r + row]).abs() < 1e-9, "{name}: Y L");
            }
        }

        // Reduced incidence: -1 at the tail, +1 at the head, the pinned row empty; and
        // A Omega A^T + e_pin e_pin^T is the core's pinned L(W^tau).
        let a = dense_mtx(&mdir.join("reduced_incidence.mtx"));
        assert_eq!((a.len(), a[0].len()), (n, m));
        for (k, e) in edges.iter().enumerate() {
            let (i, j) = (e.i as usize, e.j as usize);
            let want_i = if i == PIN { 0.0 } else { -1.0 };
            let want_j = if j == PIN { 0.0 } else { 1.0 };
            assert_eq!((a[i][k], a[j][k]), (want_i, want_j), "{name}: edge {k}");
            let column_sum: f64 = (0..n).map(|row| a[row][k].abs()).sum();
            assert_eq!(column_sum, want_i.abs() + want_j.abs());
        }
        let mut a_omega = a.clone();
        for row in a_omega.iter_mut() {
            for (x, e) in row.iter_mut().zip(edges) {
                *x *= e.tau;
            }
        }
        let mut lw = matmul(&a_omega, &transpose(&a));
        lw[PIN][PIN] += 1.0;
        let mut fb = vec![0.0; 5_000_000];
        let mut arena = Arena::new(&mut fb);
        let tp = build_pattern(Kind::Translational, d, n, edges, &mut arena).unwrap();
        let mut vals = vec![0.0; tp.nnz()];
        fill_translational(&tp, n, edges, &mut vals);
        let mut core_lw = vec![vec![0.0; n]; n];
        for c in 0..n {
            for k in tp.col_ptr[c] as usize..tp.col_ptr[c + 1] as usize {
                let row = tp.row_idx[k] as usize;
                core_lw[row][c] = vals[k];
                core_lw[c][row] = vals[k];
            }
        }
        let scale = core_lw.iter().flatten().fold(0.0f64, |s, x| s.max(x.abs()));
        assert!(
            max_abs_diff(&lw, &core_lw) <= 1e-12 * scale,
            "{name}: A Omega A^T"
        );

        // The translational factor: P^T L D L^T P = the pinned L(W^tau).
        let l = dense_mtx(&mdir.join("translational_factor_L.mtx"));
        let dd = dense_mtx(&mdir.join("translational_factor_D.mtx"));
        let pm = dense_mtx(&mdir.join("translational_perm.mtx"));
        for k in 0..n {
            assert_eq!(l[k][k], 1.0);
            assert!(
                l[k][k + 1..].iter().all(|&x| x == 0.0),
                "L lower triangular"
            );
            assert!(dd[k][k] > 0.0);
        }
        let ldl = matmul(&matmul(&l, &dd), &transpose(&l));
        let back = matmul(&matmul(&transpose(&pm), &ldl), &pm);
        assert!(
            max_abs_diff(&back, &core_lw) <= 1e-10 * scale,
            "{name}: LDL^T"
        );

        // The certificate at the solution: C X^T = 0 for X = [t - t_pin | R] (first-order
        // optimality), its translation block is the pinned L(W^tau), and x^T C x >= 0.
        let out = run(&["solve", p(&f), "-q", "-o", p(&dir.join("est.g2o"))], &[]);
        ok(&out);
        let est = read_graph(dir.join("est.g2o"), &ReadOptions::default()).unwrap();
        let ge = est.graph();
        let by_id: HashMap<u64, sesync_core::Pose> = (0..ge.n())
            .map(|k| (ge.id(k), ge.initial_pose(k).unwrap()))
            .collect();
        let poses: Vec<_> = (0..n).map(|k| by_id[&g.id(k)]).collect();
        let c = dense_mtx(&mdir.join("certificate.mtx"));
        assert_eq!(c.len(), n + d * n);
        let mut x = vec![vec![0.0; n + d * n]; d];
        for (k, pose) in poses.iter().enumerate() {
            for b in 0..d {
                x[b][k] = pose.t[b] - poses[PIN].t[b];
                for a in 0..d {
                    x[b][n + d * k + a] = pose.rotation(d)[a * d + b];
                }
            }
        }
        let cx = matmul(&c, &transpose(&x));
        let c_norm = c.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
        let x_norm = x.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
        let residual = cx.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
        assert!(
            residual <= 1e-4 * c_norm * x_norm,
            "{name}: |C X^T| = {residual:.2e} (|C| {c_norm:.1e}, |X| {x_norm:.1e})"
        );
        for i in 0..n {
            for j in 0..n {
                assert!((c[i][j] - core_lw[i][j]).abs() <= 1e-12 * scale);
            }
        }
        // tr C = tr M - tr Lambda, and tr Lambda = tr(Q~ R^T R) = the reported cost; tr M is the
        // pinned L(W^tau)'s, plus sum_e 2 d kappa_e (L(G~rho)) and tau_e |t_e|^2 (Sigma~).
        let json: serde_json::Value =
            serde_json::from_str(&ok(&run(&["solve", p(&f), "--json"], &[]))).unwrap();
        let cost = json["cost"].as_f64().unwrap();
        let trace_m: f64 = (0..n).map(|k| core_lw[k][k]).sum::<f64>()
            + edges
                .iter()
                .map(|e| {
                    let t2: f64 = e.t[..d].iter().map(|x| x * x).sum();
                    2.0 * d as f64 * e.kappa + e.tau * t2
                })
                .sum::<f64>();
        let trace_c: f64 = (0..c.len()).map(|k| c[k][k]).sum();
        assert!(
            (trace_c - (trace_m - cost)).abs() <= 1e-9 * trace_m,
            "{name}: tr C = {trace_c}, tr M - cost = {}",
            trace_m - cost
        );
        let z: Vec<f64> = (0..n + d * n)
            .map(|k| ((k * 13 + 5) % 7) as f64 - 3.0)
            .collect();
        let quad: f64 = (0..z.len())
            .map(|i| z[i] * (0..z.len()).map(|j| c[i][j] * z[j]).sum::<f64>())
            .sum();
        assert!(quad >= -1e-6 * c_norm, "{name}: z^T C z = {quad}");
    }
}

#[test]
fn export_of_a_disconnected_graph_is_one_line_and_status_2() {
    let dir = temp_dir("disconnected");
    let file = dir.join("two.g2o");
    std::fs::write(
        &file,
        "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nEDGE_SE2 5 6 1 0 0 1 0 0 1 0 1\n",
    )
    .unwrap();
    let out = run(&["export", p(&file), "--matrices", p(&dir)], &[]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(
        err.trim_end(),
        format!(
            "{}: export needs a connected graph (this one has 2 components)",
            file.display()
        )
    );
    let out = run(&["solve", p(&dir.join("missing.g2o")), "-q"], &[]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(String::from_utf8(out.stderr).unwrap().lines().count(), 1);
}

/// The acceptance command on intel (skipped without the datasets).
#[test]
fn intel_acceptance_command() {
    let dir = std::env::var_os("SESYNC_DATASETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/datasets"));
    let intel = dir.join("intel.g2o");
    if !intel.is_file() {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true and the datasets are missing at {}",
            dir.display()
        );
        eprintln!("skipped: {} not found", intel.display());
        return;
    }
    let out_dir = temp_dir("intel");
    let (g2o, tum, svg) = (
        out_dir.join("o.g2o"),
        out_dir.join("o.txt"),
        out_dir.join("o.svg"),
    );
    let out = run(
        &[
            "solve",
            p(&intel),
            "-q",
            "-o",
            p(&g2o),
            "--tum",
            p(&tum),
            "--plot",
            p(&svg),
        ],
        &[],
    );
    assert!(ok(&out).is_empty() && out.stderr.is_empty());
    let vertices = std::fs::read_to_string(&g2o)
        .unwrap()
        .lines()
        .filter(|l| l.starts_with("VERTEX_SE2 "))
        .count();
    assert_eq!(vertices, 1728);
    assert_eq!(read_tum(&tum).len(), 1728);
    assert_eq!(svg_elements(&svg).0["circle"], 1728);
}
