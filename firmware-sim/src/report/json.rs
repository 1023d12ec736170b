//! The whole run as one JSON object.

use super::GraphResult;

/// The whole run as JSON.
pub fn json(source: &str, results: &[GraphResult], total_s: f64) -> serde_json::Value {
    let failed: Vec<&str> = results
        .iter()
        .filter(|g| !g.pass)
        .map(|g| g.name.as_str())
        .collect();
    serde_json::json!({
        "budget_file": source,
        "graphs": results,
        "summary": {
            "graphs": results.len(),
            "passed": results.len() - failed.len(),
            "failed": failed,
            "core_allocations": results.iter().map(|g| g.memory.core_allocations.allocs
                + g.memory.core_allocations.reallocs).sum::<u64>(),
            "total_s": total_s,
        },
        "pass": failed.is_empty(),
    })
}
