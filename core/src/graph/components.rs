//! Connected components by union-find, and extracting one component with local numbering.

use super::{Edge, Graph};
use crate::error::{Buffer, GraphError};

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    // Path halving keeps every find near-constant amortised without recursion.
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = parent[x as usize];
    }
    x
}

/// Connected components in O((n + m) alpha(n)) with union-find in caller scratch.
///
/// `parent` and `label` must each hold at least n entries. On return `label[k]` is the component of
/// vertex k, components numbered 0.. in order of their smallest vertex; the count is returned.
pub fn connected_components(
    g: &Graph<'_>,
    parent: &mut [u32],
    label: &mut [u32],
) -> Result<usize, GraphError> {
    let n = g.n();
    if parent.len() < n || label.len() < n {
        return Err(GraphError::Capacity {
            buffer: Buffer::Index,
            capacity: parent.len().min(label.len()),
        });
    }
    let parent = &mut parent[..n];
    for (k, p) in parent.iter_mut().enumerate() {
        *p = k as u32;
    }
    for e in g.edges() {
        let a = find(parent, e.i);
        let b = find(parent, e.j);
        if a != b {
            // The smaller root wins, so a root is always the smallest vertex of its set.
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            parent[hi as usize] = lo;
        }
    }
    let mut count = 0usize;
    for k in 0..n {
        let root = find(parent, k as u32) as usize;
        if root == k {
            label[k] = count as u32;
            count += 1;
        } else {
            // root < k, so its label is already assigned.
            label[k] = label[root];
        }
    }
    Ok(count)
}

/// Extract component `c` (labels from [`connected_components`]) with dense local numbering in
/// increasing global order: `members[..nc]` maps local to global vertex, `edges_out[..mc]` receives
/// the component's edges renumbered; returns (nc, mc). `local`, `members` need n entries and
/// `edges_out` the component's edge count (m is always enough).
pub fn extract_component(
    g: &Graph<'_>,
    label: &[u32],
    c: u32,
    local: &mut [u32],
    members: &mut [u32],
    edges_out: &mut [Edge],
) -> Result<(usize, usize), GraphError> {
    let n = g.n();
    if label.len() < n || local.len() < n || members.len() < n {
        return Err(GraphError::Capacity {
            buffer: Buffer::Index,
            capacity: label.len().min(local.len()).min(members.len()),
        });
    }
    let mut nc = 0usize;
    for k in 0..n {
        if label[k] == c {
            local[k] = nc as u32;
            members[nc] = k as u32;
            nc += 1;
        }
    }
    let mut mc = 0usize;
    for e in g.edges() {
        if label[e.i as usize] == c {
            let slot = edges_out.get_mut(mc).ok_or(GraphError::Capacity {
                buffer: Buffer::Edges,
                capacity: mc,
            })?;
            let mut le = *e;
            le.i = local[e.i as usize];
            le.j = local[e.j as usize];
            *slot = le;
            mc += 1;
        }
    }
    Ok((nc, mc))
}
