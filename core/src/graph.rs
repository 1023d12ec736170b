//! The measurement graph (Section 3.2): edges (i, j, R~_ij, t~_ij, kappa_ij, tau_ij) over n poses in SE(d).
//!
//! All storage is borrowed from the caller: [`GraphStorage`] builds a graph into caller slices (a
//! `static` buffer on firmware, a `Vec` on a host) and [`Graph`] is the validated, read-only view the
//! solver works on. Vertex ids in files are arbitrary `u64`; dense indices are the ranks of the ids in
//! increasing order, and `ids` keeps the map so results can be written back with the original ids.

use crate::error::{Buffer, GraphError, Weight};

/// Largest supported dimension.
pub const MAX_D: usize = 3;

/// Rotations must satisfy ||R^T R - I||_max <= this and |det R - 1| <= this.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// One relative measurement x~_ij = (t~_ij, R~_ij) of x_i^{-1} x_j with weights (10).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Edge {
    /// Dense index of the tail pose.
    pub i: u32,
    /// Dense index of the head pose.
    pub j: u32,
    /// R~_ij, column-major with leading dimension d (only the first d*d entries are used).
    pub r: [f64; 9],
    /// t~_ij (only the first d entries are used).
    pub t: [f64; 3],
    /// Rotational concentration kappa_ij > 0.
    pub kappa: f64,
    /// Translational precision tau_ij > 0.
    pub tau: f64,
}

impl Edge {
    /// An all-zero placeholder for filling caller buffers (not a valid measurement).
    pub const ZERO: Edge = Edge {
        i: 0,
        j: 0,
        r: [0.0; 9],
        t: [0.0; 3],
        kappa: 0.0,
        tau: 0.0,
    };

    /// Entry (row, col) of R~_ij for dimension `d`.
    #[inline]
    pub fn rot(&self, d: usize, row: usize, col: usize) -> f64 {
        self.r[col * d + row]
    }
}

/// A pose (R, t) in SE(d), the same layout as an edge's measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Pose {
    /// Rotation, column-major with leading dimension d.
    pub r: [f64; 9],
    /// Translation.
    pub t: [f64; 3],
}

impl Pose {
    /// The identity pose.
    pub const IDENTITY: Pose = Pose {
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        t: [0.0; 3],
    };

    /// Identity for dimension `d` (leading dimension d).
    pub fn identity(d: usize) -> Pose {
        let mut r = [0.0; 9];
        for k in 0..d.min(MAX_D) {
            r[k * d + k] = 1.0;
        }
        Pose { r, t: [0.0; 3] }
    }
}

/// Slots of the open-addressing id table that the builder needs for `vertex_capacity` vertices.
pub const fn id_table_len(vertex_capacity: usize) -> usize {
    let want = if vertex_capacity < 4 {
        8
    } else {
        2 * vertex_capacity
    };
    want.next_power_of_two()
}

const EMPTY: u32 = u32::MAX;

/// A graph under construction in caller-provided buffers.
pub struct GraphStorage<'a> {
    d: u8,
    edges: &'a mut [Edge],
    m: usize,
    ids: &'a mut [u64],
    n: usize,
    poses: &'a mut [Option<Pose>],
    table: &'a mut [u32],
    sorted: bool,
}

impl<'a> GraphStorage<'a> {
    /// Wrap caller buffers. `table.len()` must be at least [`id_table_len`]`(ids.len())`; `poses` may be
    /// empty (initial guesses from the file are then dropped) or at least `ids.len()` long.
    pub fn new(
        edges: &'a mut [Edge],
        ids: &'a mut [u64],
        poses: &'a mut [Option<Pose>],
        table: &'a mut [u32],
    ) -> Result<Self, GraphError> {
        if ids.len() >= EMPTY as usize {
            return Err(GraphError::TooManyVertices { n: ids.len() });
        }
        let need = id_table_len(ids.len());
        if table.len() < need {
            return Err(GraphError::Capacity {
                buffer: Buffer::IdTable,
                capacity: table.len(),
            });
        }
        if !poses.is_empty() && poses.len() < ids.len() {
            return Err(GraphError::Capacity {
                buffer: Buffer::Poses,
                capacity: poses.len(),
            });
        }
        let table = &mut table[..need];
        table.fill(EMPTY);
        Ok(GraphStorage {
            d: 0,
            edges,
            m: 0,
            ids,
            n: 0,
            poses,
            table,
            sorted: true,
        })
    }

    /// Dimension fixed by the first edge or pose (0 while empty).
    pub fn dimension(&self) -> u8 {
        self.d
    }

    /// Edges added so far.
    pub fn edge_count(&self) -> usize {
        self.m
    }

    /// Vertices seen so far.
    pub fn vertex_count(&self) -> usize {
        self.n
    }

    /// Fix the dimension, or check it against the one already fixed.
    pub fn set_dimension(&mut self, d: u8) -> Result<(), GraphError> {
        if d != 2 && d != 3 {
            return Err(GraphError::Dimension {
                expected: self.d,
                found: d,
            });
        }
        if self.d == 0 {
            self.d = d;
            Ok(())
        } else if self.d == d {
            Ok(())
        } else {
            Err(GraphError::Dimension {
                expected: self.d,
                found: d,
            })
        }
    }

    fn hash(id: u64, mask: usize) -> usize {
        // SplitMix64 finaliser: ids in files are often consecutive, so mix before masking.
        let mut z = id.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (z ^ (z >> 31)) as usize & mask
    }

    /// Dense index of original id `id`, inserting it if new.
    pub fn vertex(&mut self, id: u64) -> Result<u32, GraphError> {
        let mask = self.table.len() - 1;
        let mut slot = Self::hash(id, mask);
        loop {
            let k = self.table[slot];
            if k == EMPTY {
                break;
            }
            if self.ids[k as usize] == id {
                return Ok(k);
            }
            slot = (slot + 1) & mask;
        }
        if self.n >= self.ids.len() {
            return Err(GraphError::Capacity {
                buffer: Buffer::Vertices,
                capacity: self.ids.len(),
            });
        }
        let k = self.n as u32;
        if self.n > 0 && self.ids[self.n - 1] > id {
            self.sorted = false;
        }
        self.ids[self.n] = id;
        self.table[slot] = k;
        if let Some(p) = self.poses.get_mut(self.n) {
            *p = None;
        }
        self.n += 1;
        Ok(k)
    }

    /// Add a measurement between original ids `a` -> `b`, validated (see [`validate_edge`]).
    #[allow(clippy::too_many_arguments)]
    pub fn push_edge(
        &mut self,
        d: u8,
        a: u64,
        b: u64,
        r: [f64; 9],
        t: [f64; 3],
        kappa: f64,
        tau: f64,
    ) -> Result<(), GraphError> {
        let index = self.m;
        if a == b {
            return Err(GraphError::SelfLoop {
                edge: index,
                vertex: a,
            });
        }
        self.set_dimension(d)?;
        if self.m >= self.edges.len() {
            return Err(GraphError::Capacity {
                buffer: Buffer::Edges,
                capacity: self.edges.len(),
            });
        }
        let mut e = Edge {
            i: 0,
            j: 0,
            r,
            t,
            kappa,
            tau,
        };
        validate_edge(d as usize, index, &e)?;
        e.i = self.vertex(a)?;
        e.j = self.vertex(b)?;
        self.edges[self.m] = e;
        self.m += 1;
        Ok(())
    }

    /// Record an initial guess for original id `id` (registers the vertex).
    ///
    /// A second guess for the same id must equal the first ([`GraphError::DuplicateVertex`]
    /// otherwise). Without pose storage guesses are dropped unread, so nothing is compared.
    pub fn set_pose(&mut self, d: u8, id: u64, pose: Pose) -> Result<(), GraphError> {
        self.set_dimension(d)?;
        let k = self.vertex(id)? as usize;
        if let Some(p) = self.poses.get_mut(k) {
            match p {
                Some(old) if *old != pose => {
                    return Err(GraphError::DuplicateVertex { vertex: id });
                }
                _ => *p = Some(pose),
            }
        }
        Ok(())
    }

    /// Renumber vertices so dense index order is id order, validate, and return the graph view.
    pub fn finish(&mut self) -> Result<Graph<'_>, GraphError> {
        if self.m == 0 {
            return Err(GraphError::Empty);
        }
        if !self.sorted {
            self.sort_ids();
        }
        let poses: &[Option<Pose>] = if self.poses.is_empty() {
            &[]
        } else {
            &self.poses[..self.n]
        };
        Graph::new(
            self.d as usize,
            self.n,
            &self.edges[..self.m],
            &self.ids[..self.n],
            poses,
        )
    }

    /// Permute vertices into increasing id order, using the id table as scratch (it is no longer
    /// needed once reading is done; it is rebuilt so `vertex` keeps working).
    fn sort_ids(&mut self) {
        let n = self.n;
        // table has >= 2n slots: [0, n) old->new, [n, 2n) new->old.
        let (old_to_new, rest) = self.table.split_at_mut(n);
        let new_to_old = &mut rest[..n];
        for (k, v) in new_to_old.iter_mut().enumerate() {
            *v = k as u32;
        }
        let ids = &self.ids[..n];
        new_to_old.sort_unstable_by_key(|&k| ids[k as usize]);
        for (new, &old) in new_to_old.iter().enumerate() {
            old_to_new[old as usize] = new as u32;
        }
        for e in self.edges[..self.m].iter_mut() {
            e.i = old_to_new[e.i as usize];
            e.j = old_to_new[e.j as usize];
        }
        // Apply the permutation to ids and poses along the cycles of new_to_old (destination k takes
        // the value at source new_to_old[k]); old_to_new is reused as visited flags.
        old_to_new.fill(0);
        for start in 0..n {
            if old_to_new[start] != 0 {
                continue;
            }
            // destination `dst` takes the value currently stored at source new_to_old[dst].
            let tmp_id = self.ids[start];
            let tmp_pose = self.poses.get(start).copied().flatten();
            let mut dst = start;
            loop {
                old_to_new[dst] = 1;
                let src = new_to_old[dst] as usize;
                if src == start {
                    self.ids[dst] = tmp_id;
                    if let Some(p) = self.poses.get_mut(dst) {
                        *p = tmp_pose;
                    }
                    break;
                }
                self.ids[dst] = self.ids[src];
                if !self.poses.is_empty() {
                    self.poses[dst] = self.poses[src];
                }
                dst = src;
            }
        }
        // Rebuild the hash table for the new numbering.
        self.table.fill(EMPTY);
        let mask = self.table.len() - 1;
        for k in 0..n {
            let mut slot = Self::hash(self.ids[k], mask);
            while self.table[slot] != EMPTY {
                slot = (slot + 1) & mask;
            }
            self.table[slot] = k as u32;
        }
        self.sorted = true;
    }
}

/// Check one edge's numbers: finite, kappa and tau positive, R~ a rotation within tolerance.
pub fn validate_edge(d: usize, index: usize, e: &Edge) -> Result<(), GraphError> {
    let dd = d * d;
    if e.r[..dd]
        .iter()
        .chain(e.t[..d].iter())
        .any(|x| !x.is_finite())
        || !e.kappa.is_finite()
        || !e.tau.is_finite()
    {
        return Err(GraphError::NonFinite { edge: index });
    }
    if e.kappa <= 0.0 {
        return Err(GraphError::NonPositiveWeight {
            edge: index,
            weight: Weight::Kappa,
            value: e.kappa,
        });
    }
    if e.tau <= 0.0 {
        return Err(GraphError::NonPositiveWeight {
            edge: index,
            weight: Weight::Tau,
            value: e.tau,
        });
    }
    let err = rotation_error(d, &e.r);
    if err > ROTATION_TOLERANCE {
        return Err(GraphError::NotRotation {
            edge: index,
            error: err,
        });
    }
    Ok(())
}

/// max(||R^T R - I||_max, |det R - 1|) for a column-major d x d matrix (NaN-safe: NaN gives infinity).
pub fn rotation_error(d: usize, r: &[f64; 9]) -> f64 {
    let mut err: f64 = 0.0;
    for a in 0..d {
        for b in 0..d {
            let mut s = 0.0;
            for k in 0..d {
                s += r[a * d + k] * r[b * d + k];
            }
            let target = if a == b { 1.0 } else { 0.0 };
            let e = libm::fabs(s - target);
            err = if e.is_nan() {
                f64::INFINITY
            } else {
                err.max(e)
            };
        }
    }
    let det = if d == 2 {
        r[0] * r[3] - r[2] * r[1]
    } else {
        r[0] * (r[4] * r[8] - r[7] * r[5]) - r[3] * (r[1] * r[8] - r[7] * r[2])
            + r[6] * (r[1] * r[5] - r[4] * r[2])
    };
    let e = libm::fabs(det - 1.0);
    if e.is_nan() {
        f64::INFINITY
    } else {
        err.max(e)
    }
}

/// A validated measurement graph: the read-only view the solver works on.
#[derive(Clone, Copy, Debug)]
pub struct Graph<'a> {
    d: usize,
    n: usize,
    edges: &'a [Edge],
    ids: &'a [u64],
    poses: &'a [Option<Pose>],
}

impl<'a> Graph<'a> {
    /// Validate and wrap. `ids` is either empty (ids are the dense indices) or of length n;
    /// `poses` is either empty or of length n.
    pub fn new(
        d: usize,
        n: usize,
        edges: &'a [Edge],
        ids: &'a [u64],
        poses: &'a [Option<Pose>],
    ) -> Result<Self, GraphError> {
        if d != 2 && d != 3 {
            return Err(GraphError::Dimension {
                expected: 0,
                found: d.min(255) as u8,
            });
        }
        if edges.is_empty() {
            return Err(GraphError::Empty);
        }
        if n >= u32::MAX as usize {
            return Err(GraphError::TooManyVertices { n });
        }
        if !ids.is_empty() && ids.len() != n {
            return Err(GraphError::Capacity {
                buffer: Buffer::Vertices,
                capacity: ids.len(),
            });
        }
        if !poses.is_empty() && poses.len() != n {
            return Err(GraphError::Capacity {
                buffer: Buffer::Poses,
                capacity: poses.len(),
            });
        }
        for (index, e) in edges.iter().enumerate() {
            for v in [e.i, e.j] {
                if v as usize >= n {
                    return Err(GraphError::VertexOutOfRange {
                        edge: index,
                        vertex: v,
                        n,
                    });
                }
            }
            if e.i == e.j {
                let vertex = ids.get(e.i as usize).copied().unwrap_or(e.i as u64);
                return Err(GraphError::SelfLoop {
                    edge: index,
                    vertex,
                });
            }
            validate_edge(d, index, e)?;
        }
        Ok(Graph {
            d,
            n,
            edges,
            ids,
            poses,
        })
    }

    /// Dimension d (2 or 3).
    pub fn d(&self) -> usize {
        self.d
    }
    /// Number of poses n.
    pub fn n(&self) -> usize {
        self.n
    }
    /// Number of measurements m.
    pub fn m(&self) -> usize {
        self.edges.len()
    }
    /// The measurements.
    pub fn edges(&self) -> &'a [Edge] {
        self.edges
    }
    /// Original id of dense vertex `k`.
    pub fn id(&self, k: usize) -> u64 {
        self.ids.get(k).copied().unwrap_or(k as u64)
    }
    /// Initial guess for dense vertex `k`, if the input had one.
    pub fn initial_pose(&self, k: usize) -> Option<Pose> {
        self.poses.get(k).copied().flatten()
    }
    /// Range (min, max) of kappa and of tau over the edges.
    pub fn weight_ranges(&self) -> ((f64, f64), (f64, f64)) {
        let mut k = (f64::INFINITY, f64::NEG_INFINITY);
        let mut t = (f64::INFINITY, f64::NEG_INFINITY);
        for e in self.edges {
            k = (k.0.min(e.kappa), k.1.max(e.kappa));
            t = (t.0.min(e.tau), t.1.max(e.tau));
        }
        (k, t)
    }
}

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
