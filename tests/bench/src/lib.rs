//! Helpers of the benchmark table (`benches/table.rs`): the reference figures of the datasets'
//! README and `reference.tsv`, medians and log-log fits, the line protocol between the bench and
//! the child processes it runs, and the peak RSS of the current process.
//!
//! Nothing here solves anything; the solvers are driven from the bench target (factrs is a
//! dev-dependency of this crate only).

use std::collections::HashMap;
use std::path::Path;

/// Reference figures of one data set.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Reference {
    /// Best known value of Problem 1 (`reference.tsv`, column `F_star`).
    pub f_star: Option<f64>,
    /// Reference single-thread time in seconds, excluding file reading (the midpoint of a range).
    pub time_s: Option<f64>,
    /// Whether `time_s` is the midpoint of a range such as "0.46-0.74".
    pub time_is_midpoint: bool,
    /// Reference whole-process peak RSS in MB.
    pub rss_mb: Option<f64>,
}

/// A number, or the midpoint of a range "a-b" (second value: whether it was a range); "-" and
/// anything unparsable are `None`.
pub fn parse_number_or_range(cell: &str) -> Option<(f64, bool)> {
    let cell = cell.trim();
    if let Ok(x) = cell.parse::<f64>() {
        return Some((x, false));
    }
    // A range: split at a '-' that is neither the first character nor part of an exponent.
    let bytes = cell.as_bytes();
    let split =
        (1..bytes.len()).find(|&k| bytes[k] == b'-' && !matches!(bytes[k - 1], b'e' | b'E'));
    let k = split?;
    let lo = cell[..k].trim().parse::<f64>().ok()?;
    let hi = cell[k + 1..].trim().parse::<f64>().ok()?;
    Some((0.5 * (lo + hi), true))
}

/// Reference figures by file name, from the datasets' `README.md` (markdown table: columns found by
/// their header, "file", "reference time" and "peak RSS") and `reference.tsv` (`file`, `F_star`).
/// Missing files or columns give fewer entries, never an error.
pub fn load_references(dir: &Path) -> HashMap<String, Reference> {
    let mut out: HashMap<String, Reference> = HashMap::new();
    if let Ok(text) = std::fs::read_to_string(dir.join("README.md")) {
        parse_readme_table(&text, &mut out);
    }
    if let Ok(text) = std::fs::read_to_string(dir.join("reference.tsv")) {
        parse_reference_tsv(&text, &mut out);
    }
    out
}

fn cells(line: &str) -> Vec<&str> {
    let t = line.trim().trim_start_matches('|').trim_end_matches('|');
    t.split('|').map(str::trim).collect()
}

/// Fill times and RSS from the README's markdown table.
pub fn parse_readme_table(text: &str, out: &mut HashMap<String, Reference>) {
    let mut columns: Option<(usize, Option<usize>, Option<usize>)> = None;
    for line in text.lines() {
        if !line.trim_start().starts_with('|') {
            columns = None;
            continue;
        }
        let row = cells(line);
        let Some((file, time, rss)) = columns else {
            let find = |pred: &dyn Fn(&str) -> bool| {
                row.iter().position(|c| pred(&c.to_ascii_lowercase()))
            };
            if let Some(file) = find(&|c| c == "file") {
                let time = find(&|c| c.contains("time"));
                let rss = find(&|c| c.contains("rss"));
                columns = Some((file, time, rss));
            }
            continue;
        };
        if row
            .iter()
            .all(|c| c.chars().all(|ch| ch == '-' || ch == ':'))
        {
            continue; // the separator row
        }
        let Some(name) = row.get(file) else { continue };
        let entry = out.entry(name.to_string()).or_default();
        if let Some((t, mid)) = time
            .and_then(|k| row.get(k))
            .and_then(|c| parse_number_or_range(c))
        {
            entry.time_s = Some(t);
            entry.time_is_midpoint = mid;
        }
        if let Some((r, _)) = rss
            .and_then(|k| row.get(k))
            .and_then(|c| parse_number_or_range(c))
        {
            entry.rss_mb = Some(r);
        }
    }
}

/// Fill F* from `reference.tsv` (tab-separated, header row with `file` and `F_star`).
pub fn parse_reference_tsv(text: &str, out: &mut HashMap<String, Reference>) {
    let mut lines = text.lines();
    let Some(header) = lines.next() else { return };
    let head: Vec<&str> = header.split('\t').map(str::trim).collect();
    let (Some(file), Some(fstar)) = (
        head.iter().position(|c| *c == "file"),
        head.iter().position(|c| *c == "F_star"),
    ) else {
        return;
    };
    for line in lines {
        let row: Vec<&str> = line.split('\t').map(str::trim).collect();
        if let (Some(name), Some(v)) = (row.get(file), row.get(fstar)) {
            if let Ok(v) = v.parse::<f64>() {
                out.entry(name.to_string()).or_default().f_star = Some(v);
            }
        }
    }
}

/// Median of the finite values (mean of the middle two for an even count); NaN when none.
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let k = v.len() / 2;
    if v.len() % 2 == 1 {
        v[k]
    } else {
        0.5 * (v[k - 1] + v[k])
    }
}

/// Least-squares slope of log(y) against log(x) over the pairs with both positive and finite
/// (the growth exponent); NaN with fewer than two usable points.
pub fn loglog_slope(points: &[(f64, f64)]) -> f64 {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if pts.len() < 2 {
        return f64::NAN;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    if sxx > 0.0 {
        sxy / sxx
    } else {
        f64::NAN
    }
}

/// Peak resident set size of this process in bytes (`VmHWM` of `/proc/self/status`), if readable.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line
        .trim_start_matches("VmHWM:")
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kb * 1024)
}

/// The one line a child process prints for the parent: `RESULT key=value key=value ...`
/// (values without whitespace).
pub const RESULT_TAG: &str = "RESULT";

/// Format a child's result line.
pub fn result_line(fields: &[(&str, String)]) -> String {
    let mut s = String::from(RESULT_TAG);
    for (k, v) in fields {
        s.push(' ');
        s.push_str(k);
        s.push('=');
        s.push_str(&v.replace(char::is_whitespace, "_"));
    }
    s
}

/// Parse the last result line of a child's standard output.
pub fn parse_result(stdout: &str) -> Option<HashMap<String, String>> {
    let line = stdout.lines().rev().find(|l| l.starts_with(RESULT_TAG))?;
    Some(
        line.split_whitespace()
            .skip(1)
            .filter_map(|kv| kv.split_once('='))
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_and_numbers() {
        assert_eq!(parse_number_or_range("0.02"), Some((0.02, false)));
        assert_eq!(parse_number_or_range("0.46-0.74"), Some((0.6, true)));
        assert_eq!(parse_number_or_range("1e-3"), Some((1e-3, false)));
        assert_eq!(parse_number_or_range("-"), None);
    }

    #[test]
    fn readme_table() {
        let text =
            "x\n| file | d | reference time (s) | reference peak RSS (MB) |\n|---|---|---|---|\n\
                    | a.g2o | 3 | 0.46-0.74 | 86 |\n| b.g2o | 2 | - | - |\n";
        let mut m = HashMap::new();
        parse_readme_table(text, &mut m);
        assert!((m["a.g2o"].time_s.unwrap_or(0.0) - 0.6).abs() < 1e-12);
        assert!(m["a.g2o"].time_is_midpoint);
        assert_eq!(m["a.g2o"].rss_mb, Some(86.0));
        assert_eq!(m["b.g2o"].time_s, None);
    }

    #[test]
    fn slope_and_median() {
        let pts: Vec<(f64, f64)> = (1..5).map(|k| (k as f64, (k * k) as f64)).collect();
        assert!((loglog_slope(&pts) - 2.0).abs() < 1e-12);
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
    }

    #[test]
    fn protocol_round_trip() {
        let line = result_line(&[("a", "1.5".into()), ("b", "x y".into())]);
        let m = parse_result(&format!("noise\n{line}\n")).unwrap_or_default();
        assert_eq!(m["a"], "1.5");
        assert_eq!(m["b"], "x_y");
    }
}
