//! The human report: three aligned tables (memory, work, result), warnings, failures, a summary.

use std::fmt::Write as _;

use super::{pct, Check, Counter, GraphResult};

fn kib(bytes: usize) -> String {
    if bytes >= 10 << 20 {
        format!("{:.1} MiB", bytes as f64 / (1 << 20) as f64)
    } else {
        format!("{:.1} KiB", bytes as f64 / 1024.0)
    }
}

fn opt_kib(x: Option<usize>) -> String {
    x.map_or("-".into(), kib)
}

fn counter(c: Counter) -> String {
    match c.budget {
        Some(b) => format!("{}/{}", c.used, b),
        None => format!("{}/-", c.used),
    }
}

fn sci(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.10e}")
    } else {
        "-".into()
    }
}

/// Render rows as an aligned table (first row is the header).
fn table(rows: &[Vec<String>]) -> String {
    let cols = rows.iter().map(Vec::len).max().unwrap_or(0);
    let mut w = vec![0usize; cols];
    for r in rows {
        for (k, c) in r.iter().enumerate() {
            w[k] = w[k].max(c.chars().count());
        }
    }
    let mut out = String::new();
    for (i, r) in rows.iter().enumerate() {
        let line: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(k, c)| {
                if k == 0 {
                    format!("{c:<width$}", width = w[k])
                } else {
                    format!("{c:>width$}", width = w[k])
                }
            })
            .collect();
        let _ = writeln!(out, "{}", line.join("  ").trim_end());
        if i == 0 {
            let total: usize = w.iter().sum::<usize>() + 2 * cols.saturating_sub(1);
            let _ = writeln!(out, "{}", "-".repeat(total));
        }
    }
    out
}

/// A header row.
fn header(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

const MEMORY: [&str; 14] = [
    "memory",
    "d",
    "poses",
    "edges",
    "arena",
    "plan",
    "scratch",
    "needed",
    "high-water",
    "plan/hw",
    "buffers",
    "stack",
    "stack hw",
    "allocs",
];

const WORK: [&str; 7] = [
    "work (used/budget)",
    "rank",
    "rtr iters",
    "HVPs",
    "CG iters",
    "eig iters",
    "time ms",
];

const RESULT: [&str; 11] = [
    "result",
    "status",
    "cert",
    "sdp",
    "cost",
    "lower bound",
    "rel gap",
    "golden diff",
    "F* diff",
    "wall s",
    "check",
];

fn memory_row(g: &GraphResult) -> Vec<String> {
    let m = &g.memory;
    let num = |x: Option<usize>| x.map_or("-".into(), |v| v.to_string());
    vec![
        g.name.clone(),
        num(g.d),
        num(g.poses),
        num(g.edges),
        kib(m.arena_budget_bytes),
        opt_kib(m.plan.map(|p| p.bytes)),
        opt_kib(m.plan_scratch.map(|p| p.bytes)),
        opt_kib(m.arena_needed_bytes),
        opt_kib(m.arena_high_water.map(|p| p.bytes)),
        m.plan_over_high_water
            .map_or("-".into(), |x| format!("+{}", pct(x))),
        kib(m.buffers_bytes),
        kib(m.stack_budget_bytes),
        format!(
            "{}{}",
            if m.stack_saturated { ">=" } else { "" },
            kib(m.stack_high_water_bytes)
        ),
        (m.core_allocations.allocs + m.core_allocations.reallocs + m.core_allocations.frees)
            .to_string(),
    ]
}

fn work_row(g: &GraphResult) -> Vec<String> {
    if let Some(w) = &g.work {
        vec![
            g.name.clone(),
            counter(w.rank),
            counter(w.rtr_iterations),
            counter(w.hvps),
            counter(w.cg_iterations),
            counter(w.eig_iterations),
            counter(w.time_ms),
        ]
    } else {
        vec![g.name.clone(), "-".into()]
    }
}

fn result_row(g: &GraphResult) -> Vec<String> {
    let verdict = if g.pass { "ok" } else { "FAIL" }.to_string();
    if let Some(r) = &g.result {
        vec![
            g.name.clone(),
            r.status.into(),
            if r.certified { "yes" } else { "no" }.into(),
            if r.sdp_certified { "yes" } else { "no" }.into(),
            sci(r.cost),
            sci(r.lower_bound),
            format!("{:.2e}", r.relative_gap),
            g.golden
                .cost_rel_diff
                .map_or("-".into(), |x| format!("{x:.1e}")),
            g.golden
                .reference_rel_diff
                .map_or("-".into(), |x| format!("{x:+.1e}")),
            format!("{:.3}", g.wall_s),
            verdict,
        ]
    } else {
        let mut row = vec![g.name.clone(), g.outcome.into()];
        row.extend((0..7).map(|_| "-".to_string()));
        row.push(format!("{:.3}", g.wall_s));
        row.push(verdict);
        row
    }
}

/// The human report.
pub fn text(source: &str, results: &[GraphResult], total_s: f64) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "firmware-sim: {} graph(s) from {source}\n",
        results.len()
    );
    let mut mem = vec![header(&MEMORY)];
    let mut work = vec![header(&WORK)];
    let mut res = vec![header(&RESULT)];
    for g in results {
        mem.push(memory_row(g));
        work.push(work_row(g));
        res.push(result_row(g));
    }
    out.push_str(&table(&mem));
    out.push('\n');
    out.push_str(&table(&work));
    out.push('\n');
    out.push_str(&table(&res));
    let _ = writeln!(
        out,
        "\narena: the budget; plan: what the solve holds; scratch: what planning holds (same arena, \
         before the solve); needed: max of both; buffers: graph storage, line, poses, reports; \
         stack hw: deepest stack byte the core wrote (painted stack); allocs: allocator calls while \
         the core ran (must be 0). Work limits are hard limits inside the solver, per connected \
         component (the eigen-solver budget covers all saddle escapes together)."
    );
    summary(&mut out, results, total_s);
    out
}

/// Warnings (failed non-fatal checks), failures, and the pass count.
fn summary(out: &mut String, results: &[GraphResult], total_s: f64) {
    let failed: Vec<&GraphResult> = results.iter().filter(|g| !g.pass).collect();
    let warned: Vec<(&GraphResult, &Check)> = results
        .iter()
        .flat_map(|g| {
            g.checks
                .iter()
                .filter(|c| !c.ok && !c.fatal)
                .map(move |c| (g, c))
        })
        .collect();
    for (g, c) in &warned {
        let _ = writeln!(out, "warning: {}: {}: {}", g.name, c.name, c.detail);
    }
    for g in &failed {
        for c in g.checks.iter().filter(|c| !c.ok && c.fatal) {
            let _ = writeln!(out, "FAIL: {}: {}: {}", g.name, c.name, c.detail);
        }
    }
    let _ = writeln!(
        out,
        "\n{} of {} graph(s) passed in {total_s:.2} s{}",
        results.len() - failed.len(),
        results.len(),
        if failed.is_empty() {
            ""
        } else {
            "; see FAIL lines"
        }
    );
}
