//! The `firmware-sim` binary end to end: the bundled fixtures, impossible budgets, tiny work
//! budgets, bad budget files, capacity planning, and the datasets (when present). No timing
//! assertions.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_firmware-sim"))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the crate lives in the workspace")
        .to_path_buf()
}

fn fixture(name: &str) -> String {
    repo()
        .join("fixtures")
        .join(name)
        .display()
        .to_string()
        .replace('\\', "/")
}

/// A budget file in this test's own temporary directory.
fn budget_file(test: &str, text: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("firmware-sim-{test}"));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("budget.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn run(cmd: &mut Command) -> (Output, String, String) {
    let out = cmd.output().expect("the binary runs");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        !stderr.contains("panicked"),
        "the binary panicked:\n{stderr}"
    );
    (out, stdout, stderr)
}

fn json(stdout: &str) -> Value {
    serde_json::from_str(stdout).unwrap_or_else(|e| panic!("not JSON ({e}):\n{stdout}"))
}

fn check<'a>(g: &'a Value, name: &str) -> Option<&'a Value> {
    g["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
}

const SMALL_DEFAULTS: &str = "
[defaults]
arena_bytes = 4_000_000
stack_bytes = 262_144
max_vertices = 300
max_edges = 400
must_certify = true
";

#[test]
fn bundled_fixtures_pass_with_their_budgets() {
    let (out, stdout, _) = run(&mut bin());
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("6 of 6 graph(s) passed"), "{stdout}");

    let (out, stdout, _) = run(bin().arg("--json"));
    assert_eq!(out.status.code(), Some(0));
    let v = json(&stdout);
    assert_eq!(v["pass"], true);
    assert_eq!(v["summary"]["core_allocations"], 0);
    let graphs = v["graphs"].as_array().unwrap();
    assert_eq!(graphs.len(), 6);
    let mut dims = Vec::new();
    for g in graphs {
        let name = g["name"].as_str().unwrap();
        assert_eq!(g["pass"], true, "{name}");
        assert_eq!(g["outcome"], "solved", "{name}");
        dims.push(g["d"].as_u64().unwrap());
        let poses = g["poses"].as_u64().unwrap();
        assert!((50..=1100).contains(&poses), "{name}: {poses}");
        // Zero core allocations: the counting allocator saw no call while the core ran.
        let a = &g["memory"]["core_allocations"];
        assert_eq!(
            (
                a["allocs"].as_u64(),
                a["reallocs"].as_u64(),
                a["frees"].as_u64()
            ),
            (Some(0), Some(0), Some(0)),
            "{name}"
        );
        // The plan (staircase up to r_max) bounds the high-water mark; plan_exact (checked below)
        // says it equals the plan's peak for the rank reached.
        let m = &g["memory"];
        let plan = m["plan"]["bytes"].as_u64().unwrap();
        let hw = m["arena_high_water"]["bytes"].as_u64().unwrap();
        assert!(hw <= plan, "{name}: {plan} vs {hw}");
        assert!(m["plan"]["f64s"].as_u64() >= m["arena_high_water"]["f64s"].as_u64());
        assert!(m["plan"]["indices"].as_u64() >= m["arena_high_water"]["indices"].as_u64());
        assert!(
            m["arena_needed_bytes"].as_u64().unwrap() <= m["arena_budget_bytes"].as_u64().unwrap()
        );
        let stack = m["stack_high_water_bytes"].as_u64().unwrap();
        assert!(stack > 0 && stack < m["stack_budget_bytes"].as_u64().unwrap());
        assert_eq!(m["stack_saturated"], false);
        // Streamed in small chunks, not handed over whole.
        assert!(m["source_reads"].as_u64().unwrap() > 10);
        assert_eq!(m["source_chunk"], 64);
        // Result and goldens.
        let r = &g["result"];
        assert_eq!(r["certified"], true, "{name}");
        assert_eq!(r["status"], "globally_optimal");
        for key in ["cost", "lower_bound", "gap", "relative_gap"] {
            assert!(r[key].is_number(), "{name}: {key}");
        }
        assert!(g["golden"]["cost_rel_diff"].as_f64().unwrap() <= 1e-9);
        assert_eq!(g["golden"]["status_match"], true);
        // Every counter against its budget.
        for key in [
            "rank",
            "rtr_iterations",
            "hvps",
            "cg_iterations",
            "eig_iterations",
            "time_ms",
        ] {
            let c = &g["work"][key];
            let used = c["used"].as_u64().unwrap();
            let budget = c["budget"].as_u64().unwrap();
            assert!(used <= budget, "{name}: {key} {used} > {budget}");
        }
        for name in [
            "core_allocations",
            "plan_exact",
            "must_certify",
            "golden_cost",
        ] {
            assert_eq!(check(g, name).unwrap()["ok"], true, "{name}");
        }
    }
    dims.sort_unstable();
    dims.dedup();
    assert_eq!(dims, vec![2, 3], "fixtures cover 2D and 3D");
}

#[test]
fn impossible_arena_fails_gracefully() {
    let text = format!(
        "{SMALL_DEFAULTS}\narena_bytes = 10_000\n[[graph]]\nfile = \"{}\"\n",
        fixture("cube3d_s6_lc03.g2o")
    )
    .replace("arena_bytes = 4_000_000\n", "");
    let path = budget_file("impossible-arena", &text);
    let (out, stdout, _) = run(bin().arg("--budget").arg(&path));
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains("does not fit"), "{stdout}");
    assert!(stdout.contains("the budget gives 10000 bytes"), "{stdout}");

    let (out, stdout, _) = run(bin().arg("--budget").arg(&path).arg("--json"));
    assert_eq!(out.status.code(), Some(1));
    let v = json(&stdout);
    let g = &v["graphs"][0];
    assert_eq!(g["outcome"], "does_not_fit");
    assert_eq!(g["pass"], false);
    assert!(g["error"].as_str().unwrap().contains("does not fit"));
    assert_eq!(g["memory"]["core_allocations"]["allocs"], 0);
}

#[test]
fn graph_larger_than_its_buffers_is_reported() {
    let text = format!(
        "{SMALL_DEFAULTS}\n[[graph]]\nfile = \"{}\"\nmax_edges = 50\n",
        fixture("cube3d_s6_lc03.g2o")
    );
    let path = budget_file("small-buffers", &text);
    let (out, stdout, _) = run(bin().arg("--budget").arg(&path));
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains("raise max_edges"), "{stdout}");
}

#[test]
fn tiny_hvp_budget_stops_within_it_and_is_not_certified() {
    let text = format!(
        "{SMALL_DEFAULTS}\n[[graph]]\nfile = \"{}\"\nhvps = 3\n",
        fixture("cube3d_s6_lc03.g2o")
    );
    let path = budget_file("tiny-hvps", &text);
    let (out, stdout, _) = run(bin().arg("--budget").arg(&path).arg("--json"));
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    let v = json(&stdout);
    let g = &v["graphs"][0];
    assert_eq!(g["outcome"], "solved");
    assert_eq!(g["result"]["status"], "budget_exhausted");
    assert_eq!(g["result"]["certified"], false);
    let hvps = &g["work"]["hvps"];
    assert!(hvps["used"].as_u64().unwrap() <= 3);
    assert_eq!(hvps["budget"], 3);
    // The only failing check is must_certify: the budget held, memory held, no allocation.
    let failed: Vec<&str> = g["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["ok"] == false && c["fatal"] == true)
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(failed, vec!["must_certify"], "{stdout}");

    // The table says so too.
    let (_, text, _) = run(bin().arg("--budget").arg(&path));
    assert!(text.contains("budget_exhausted"), "{text}");
    assert!(
        text.contains("FAIL: cube3d_s6_lc03: must_certify"),
        "{text}"
    );
}

#[test]
fn time_budget_is_a_hard_limit() {
    // No time at all: the solver does no trust-region iteration, ends budget_exhausted with a true
    // (loose) bound, and the fatal time check reports the overshoot of rounding and bounding.
    let text = format!(
        "{SMALL_DEFAULTS}\n[[graph]]\nfile = \"{}\"\ntime_ms = 0\n",
        fixture("cube3d_s6_lc03.g2o")
    );
    let path = budget_file("tiny-time", &text);
    let (out, stdout, _) = run(bin().arg("--budget").arg(&path).arg("--json"));
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    let v = json(&stdout);
    let g = &v["graphs"][0];
    assert_eq!(g["result"]["status"], "budget_exhausted", "{stdout}");
    assert_eq!(g["result"]["certified"], false);
    assert_eq!(g["work"]["rtr_iterations"]["used"], 0, "{stdout}");
    let time = check(g, "time").unwrap();
    assert_eq!(time["fatal"], true);
    assert_eq!(time["ok"], false);
}

#[test]
fn bad_budget_files_are_setup_errors() {
    let missing = repo().join("fixtures").join("no-such-budget.toml");
    let (out, _, err) = run(bin().arg("--budget").arg(&missing));
    assert_eq!(out.status.code(), Some(2));
    assert!(err.contains("cannot read budget file"), "{err}");

    let cases = [
        (
            "not-toml",
            "[[graph]\nfile = 1".to_string(),
            "bad budget file",
        ),
        (
            "unknown-key",
            format!("{SMALL_DEFAULTS}\n[[graph]]\nfile = \"x.g2o\"\narena = 5\n"),
            "unknown field",
        ),
        (
            "missing-arena",
            "[[graph]]\nfile = \"x.g2o\"\nstack_bytes = 100000\n".to_string(),
            "arena_bytes",
        ),
        (
            "bad-status",
            format!("{SMALL_DEFAULTS}\n[[graph]]\nfile = \"x.g2o\"\ngolden_status = \"fine\"\n"),
            "golden_status",
        ),
        (
            "missing-graph",
            format!("{SMALL_DEFAULTS}\n[[graph]]\nfile = \"no-such-graph.g2o\"\n"),
            "cannot read",
        ),
        (
            "tiny-stack",
            format!("{SMALL_DEFAULTS}\nstack_bytes = 1000\n[[graph]]\nfile = \"x.g2o\"\n")
                .replace("stack_bytes = 262_144\n", ""),
            "stack_bytes",
        ),
    ];
    for (test, text, want) in cases {
        let path = budget_file(test, &text);
        let (out, _, err) = run(bin().arg("--budget").arg(&path));
        assert_eq!(out.status.code(), Some(2), "{test}: {err}");
        assert!(err.contains(want), "{test}: {err}");
    }
}

#[test]
fn malformed_graph_is_a_failed_graph_not_a_crash() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("firmware-sim-malformed");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("bad.g2o"),
        "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nEDGE_SE2 0 x\n",
    )
    .unwrap();
    let path = dir.join("budget.toml");
    std::fs::write(
        &path,
        format!("{SMALL_DEFAULTS}\n[[graph]]\nfile = \"bad.g2o\"\n"),
    )
    .unwrap();
    let (out, stdout, _) = run(bin().arg("--budget").arg(&path));
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains("line 2"), "{stdout}");
}

#[test]
fn capacity_plan_matches_the_simulated_run() {
    // The exact plan of a file (`plan --file`, no solve) equals the arena high-water mark that the
    // simulated firmware measured when solving it (with r_max at the rank it certifies at, so the
    // staircase's peak is the plan's).
    let file = fixture("cube3d_s6_lc03.g2o");
    let (out, stdout, _) = run(bin().args(["plan", "--file", &file, "--r-max", "5", "--json"]));
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    let plan = json(&stdout);
    assert_eq!(plan["exact"], true);
    let text = format!("{SMALL_DEFAULTS}\nr_max = 5\n[[graph]]\nfile = \"{file}\"\n");
    let path = budget_file("capacity_plan", &text);
    let (out, stdout, _) = run(bin().arg("--budget").arg(&path).arg("--json"));
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    let v = json(&stdout);
    let g = &v["graphs"][0];
    assert_eq!(g["result"]["certified"], true);
    let hw = &g["memory"]["arena_high_water"];
    assert_eq!(plan["estimate"]["solve_f64s"], hw["f64s"], "{stdout}");
    assert_eq!(plan["estimate"]["solve_indices"], hw["indices"], "{stdout}");

    // Synthetic estimate plus the largest graph that fits an arena.
    let (out, stdout, _) = run(bin().args([
        "plan", "--poses", "1000", "--edges", "1200", "--d", "3", "--arena", "2000000",
    ]));
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("estimate"), "{stdout}");
    assert!(
        stdout.contains("Fill-in depends on the graph's structure"),
        "{stdout}"
    );
    assert!(stdout.contains("does not fit"), "{stdout}");
    assert!(stdout.contains("Largest graph that fits"), "{stdout}");
    let (_, stdout, _) = run(bin().args([
        "plan", "--poses", "1000", "--edges", "1200", "--d", "3", "--arena", "2000000", "--json",
    ]));
    let v = json(&stdout);
    let best = &v["largest_fitting"];
    assert!(best["arena_bytes"].as_u64().unwrap() <= 2_000_000);
    assert!(best["poses"].as_u64().unwrap() < 1000);
    assert_eq!(v["fits"], false);

    // Bad requests are setup errors, not panics.
    for args in [
        vec!["plan", "--poses", "10", "--edges", "3", "--d", "2"],
        vec!["plan", "--poses", "10", "--d", "4"],
        vec!["plan"],
    ] {
        let (out, _, err) = run(bin().args(&args));
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    }
}

/// The README's bytes-per-pose table is what `firmware-sim plan --file` prints for the fixtures.
#[test]
fn readme_bytes_per_pose_table_matches_the_plan() {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let mut rows = 0;
    for line in readme.lines() {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        // | graph | d | poses | edges | fw arena | B/pose | total B/pose | host arena | B/pose |
        if cells.len() != 11 || !Path::new(&fixture(&format!("{}.g2o", cells[1]))).exists() {
            continue;
        }
        let num = |k: usize| cells[k].parse::<u64>().unwrap();
        let file = fixture(&format!("{}.g2o", cells[1]));
        let (_, fw, _) = run(bin().args(["plan", "--file", &file, "--firmware", "--json"]));
        let (_, host, _) = run(bin().args(["plan", "--file", &file, "--json"]));
        let (fw, host) = (&json(&fw)["estimate"], &json(&host)["estimate"]);
        let n = fw["poses"].as_u64().unwrap();
        assert_eq!(n, num(3), "{line}");
        assert_eq!(fw["edges"].as_u64().unwrap(), num(4), "{line}");
        let arena = fw["arena_bytes"].as_u64().unwrap();
        assert_eq!(arena, num(5), "{line}");
        assert_eq!((arena as f64 / n as f64).round() as u64, num(6), "{line}");
        let total = fw["total_bytes"].as_u64().unwrap();
        assert_eq!((total as f64 / n as f64).round() as u64, num(7), "{line}");
        let host_arena = host["arena_bytes"].as_u64().unwrap();
        assert_eq!(host_arena, num(8), "{line}");
        assert_eq!(
            (host_arena as f64 / n as f64).round() as u64,
            num(9),
            "{line}"
        );
        rows += 1;
    }
    assert_eq!(rows, 7, "the README's table has a row per listed fixture");
}

#[test]
fn datasets_certify_within_their_budgets() {
    let dir = std::env::var_os("SESYNC_DATASETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join("..").join("shared").join("datasets"));
    if !dir.join("intel.g2o").exists() {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true and the datasets are missing at {}",
            dir.display()
        );
        eprintln!("skipping: no datasets in {}", dir.display());
        return;
    }
    let budget = repo().join("fixtures").join("datasets-budget.toml");
    let (out, stdout, _) = run(bin()
        .arg("--budget")
        .arg(&budget)
        .arg("--datasets")
        .arg(&dir)
        .arg("--json"));
    let v = json(&stdout);
    let failed = &v["summary"]["failed"];
    assert_eq!(out.status.code(), Some(0), "failed: {failed}");
    assert_eq!(v["graphs"].as_array().unwrap().len(), 12);
    assert_eq!(v["summary"]["core_allocations"], 0);
    for g in v["graphs"].as_array().unwrap() {
        assert_eq!(g["result"]["sdp_certified"], true, "{}", g["name"]);
    }
}
