//! The Cortex-M7 image's embedded graphs solved on the host: the lines the image must print under
//! QEMU (`firmware-sim/cortex-m7/run-qemu.sh` compares them), and the arena it must reserve.

use sesync_core::g2o::DEFAULT_LINE_CAPACITY;
use sesync_core::graph::id_table_len;
use sesync_core::plan::Plan;
use sesync_core::solver::Options;
use sesync_core::{Edge, Pose};
use sesync_std::solve::{describe_solve_error, solve_graph_as_firmware};

/// The image's graphs (the same files its `include_bytes!` embeds).
pub const GRAPHS: [(&str, &[u8]); 3] = [
    ("cube3d_s7", include_bytes!("../../fixtures/cube3d_s7.g2o")),
    (
        "grid2d_s23",
        include_bytes!("../../fixtures/grid2d_s23.g2o"),
    ),
    ("cube3d_s8", include_bytes!("../../fixtures/cube3d_s8.g2o")),
];

/// The image's options: the firmware defaults (staircase held at rank d).
pub fn options(d: usize) -> Options {
    Options::firmware(d)
}

/// What the image needs: arena words (planning scratch and solve, one split buffer), and the
/// vertex and edge capacity of its graph buffers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Needs {
    pub arena_words: usize,
    pub max_n: usize,
    pub max_m: usize,
}

/// One `graph ...` line per embedded graph, as the image prints it, and what the image needs.
pub fn expected() -> Result<(String, Needs), String> {
    let mut out = String::new();
    let mut needs = Needs::default();
    for (name, bytes) in GRAPHS {
        let loaded = sesync_std::read_graph_from_bytes(bytes, &sesync_std::ReadOptions::default())
            .map_err(|e| format!("{name}: {e}"))?;
        let g = loaded.graph();
        let (d, n, m) = (g.d(), g.n(), g.m());
        let sol = solve_graph_as_firmware(&g, &options(d)).map_err(|e| describe_solve_error(&e))?;
        let words = |r: sesync_core::Req| r.f64s + r.idx.div_ceil(2);
        let scratch = Plan::scratch_req(d, n, m);
        needs.arena_words = needs
            .arena_words
            .max(words(sol.plan.total))
            .max(words(scratch));
        needs.max_n = needs.max_n.max(n);
        needs.max_m = needs.max_m.max(m);
        let buffers = m * std::mem::size_of::<Edge>()
            + n * (std::mem::size_of::<u64>() + std::mem::size_of::<Pose>())
            + id_table_len(n) * 4
            + DEFAULT_LINE_CAPACITY;
        let r = sol.report;
        out += &format!(
            "graph {name} d={d} poses={n} edges={m} status={} certified={} cost={:?} ram={}\n",
            sesync_std::solve::status_name(r.status),
            r.certified,
            r.cost,
            sol.high_water.bytes() + buffers
        );
    }
    Ok((out, needs))
}
