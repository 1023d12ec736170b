//! [`GraphStorage`]: a graph built into caller buffers, with the id table and the renumbering into
//! id order.

use super::{validate_edge, Edge, Graph, Pose};
use crate::error::{Buffer, GraphError};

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

    /// Add a measurement between original ids `a` -> `b` with its rotation packed (`q`, see
    /// [`super::pack_rotation`]), validated (see [`validate_edge`]).
    #[allow(clippy::too_many_arguments)]
    pub fn push_edge(
        &mut self,
        d: u8,
        a: u64,
        b: u64,
        q: [f64; 4],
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
            q,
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
