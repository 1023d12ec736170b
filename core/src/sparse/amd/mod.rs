//! Approximate minimum degree ordering (Amestoy, Davis and Duff, 1996), written from the paper's
//! description: a quotient graph of variables and elements in one index array, approximate
//! external degrees, element absorption (including aggressive absorption), mass elimination,
//! supervariable detection by hashing, and dense-row postponement.
//!
//! Every node of the graph is a *variable* (a principal supervariable still to be eliminated), an
//! *element* (a pivot already eliminated, standing for the clique of its remaining neighbours), or
//! dead (absorbed into another supervariable or element). A variable's list in `iw` holds its
//! elements first (`elen` of them) and then its variable neighbours; an element's list holds its
//! variables. Lists may hold stale entries, which are pruned when the list is next scanned.

mod eliminate;
mod quotient;

use super::csc::CscRef;
use super::SparseError;
use crate::workspace::{Arena, Req};

/// A principal variable, still to be eliminated.
const VAR: u32 = 0;
/// A principal variable in the pivot's new element during the current step.
const LME: u32 = 1;
/// A live element (an eliminated pivot).
const ELEM: u32 = 2;
/// A non-principal variable: merged into a supervariable or mass-eliminated.
const MERGED: u32 = 3;
/// An element absorbed into a newer one.
const DEAD: u32 = 4;
/// A dense variable, taken out of the graph and ordered last.
const DENSE: u32 = 5;

/// Number of n-length index arrays (plus one extra slot for the degree-list heads).
const N_ARRAYS: usize = 15;

/// Size of the quotient-graph array: both triangles' off-diagonals (at most 2 nnz_upper) and n
/// of elbow room. The quotient graph never needs more than the original lists (Amestoy, Davis and
/// Duff 1996: an element's list replaces those of the variables it absorbs), and a new element has
/// at most n entries, so a compaction always makes room; compaction keeps every list's order, so
/// the ordering does not depend on this size, only the number of compactions does.
const fn iw_len(n: usize, nnz_upper: usize) -> usize {
    nnz_upper.saturating_mul(2).saturating_add(n)
}

/// Index scratch for [`order`] on an n x n upper pattern with `nnz_upper` entries.
pub const fn order_req(n: usize, nnz_upper: usize) -> Req {
    order_req_lending(n, nnz_upper, 0)
}

/// Index scratch for [`order_lending`] with a loan of `loan` indices: the arrays are taken from
/// the loan while they fit (`Carver`: the n-arrays first, in order, then `iw`), the others
/// from the arena.
pub const fn order_req_lending(n: usize, nnz_upper: usize, loan: usize) -> Req {
    let mut left = loan;
    let mut arena = 0usize;
    let mut k = 0;
    while k <= N_ARRAYS {
        // N_ARRAYS arrays of n, then iw.
        let len = if k == 0 {
            n.saturating_add(1)
        } else if k < N_ARRAYS {
            n
        } else {
            iw_len(n, nnz_upper)
        };
        if len <= left {
            left -= len;
        } else {
            arena = arena.saturating_add(len);
        }
        k += 1;
    }
    Req::idx(arena)
}

/// What the ordering run did, for diagnostics and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Info {
    /// Garbage collections of the quotient graph.
    pub compactions: usize,
    /// Variables set aside as dense (ordered last).
    pub dense: usize,
}

/// Fill-reducing order of the matrix with upper triangle `a`; `perm[k]` is pivot k's original index.
pub fn order(a: &CscRef<'_>, perm: &mut [u32], arena: &mut Arena<'_>) -> Result<Info, SparseError> {
    order_lending(a, perm, &mut [], arena)
}

/// [`order`], with `loan` (memory the caller has carved but not yet uses) taken as scratch
/// before the arena ([`order_req_lending`]). The loan's contents are lost.
pub fn order_lending(
    a: &CscRef<'_>,
    perm: &mut [u32],
    loan: &mut [u32],
    arena: &mut Arena<'_>,
) -> Result<Info, SparseError> {
    a.validate_upper()?;
    let n = a.ncols;
    super::csc::check_len(perm.len(), n)?;
    if n == 0 {
        return Ok(Info::default());
    }
    let iwlen = iw_len(n, a.nnz());
    if iwlen > u32::MAX as usize {
        return Err(SparseError::TooLarge { n, nnz: a.nnz() });
    }
    arena.check(order_req_lending(n, a.nnz(), loan.len()))?;
    super::scoped(arena, |s| {
        let mut c = Carver { loan, arena: s };
        run(a, perm, iwlen, &mut c)
    })
}

/// Takes each array from the loan while it fits, else from the arena (zeroed either way).
struct Carver<'l, 'x, 'a> {
    loan: &'l mut [u32],
    arena: &'x mut Arena<'a>,
}

impl<'l, 'a: 'l> Carver<'l, '_, 'a> {
    fn idx(&mut self, len: usize) -> Result<&'l mut [u32], SparseError> {
        if len <= self.loan.len() {
            let (head, rest) = core::mem::take(&mut self.loan).split_at_mut(len);
            self.loan = rest;
            head.fill(0);
            Ok(head)
        } else {
            Ok(self.arena.idx(len)?)
        }
    }
}

/// Allocates the quotient graph, eliminates every node, and writes the order.
fn run<'l, 'a: 'l>(
    a: &CscRef<'_>,
    perm: &mut [u32],
    iwlen: usize,
    s: &mut Carver<'l, '_, 'a>,
) -> Result<Info, SparseError> {
    let n = a.ncols;
    // The order of [`order_req_lending`]: the n-arrays, then iw.
    let head = s.idx(n + 1)?;
    let pe = s.idx(n)?;
    let len = s.idx(n)?;
    let elen = s.idx(n)?;
    let nv = s.idx(n)?;
    let degree = s.idx(n)?;
    let w = s.idx(n)?;
    let kind = s.idx(n)?;
    let next = s.idx(n)?;
    let last = s.idx(n)?;
    let hhead = s.idx(n)?;
    let hnext = s.idx(n)?;
    let hval = s.idx(n)?;
    let mnext = s.idx(n)?;
    let mtail = s.idx(n)?;
    let iw = s.idx(iwlen)?;
    let mut g = Graph {
        n,
        iw,
        pfree: 0,
        pe,
        len,
        elen,
        nv,
        degree,
        w,
        kind,
        head,
        next,
        last,
        hhead,
        hnext,
        hval,
        mnext,
        mtail,
        wflg: 1,
        lemax: 0,
        nel: 0,
        mindeg: 0,
        out: perm,
        nout: 0,
        compactions: 0,
        dense: 0,
    };
    g.build(a);
    g.init();
    while g.nel < n {
        let k = g.select_pivot()?;
        g.eliminate(k)?;
    }
    g.emit_dense();
    if g.nout != n {
        return Err(SparseError::Internal);
    }
    Ok(Info {
        compactions: g.compactions,
        dense: g.dense,
    })
}

/// The quotient graph and the bookkeeping of the elimination.
struct Graph<'s, 'p> {
    /// Order of the matrix.
    n: usize,
    /// All adjacency lists, back to back, with free space after `pfree`.
    iw: &'s mut [u32],
    /// First free slot of `iw`.
    pfree: usize,
    /// Start of each node's list in `iw`.
    pe: &'s mut [u32],
    /// Length of each node's list (0 once the node is dead).
    len: &'s mut [u32],
    /// Number of elements at the front of a variable's list.
    elen: &'s mut [u32],
    /// Size of each supervariable (number of original variables it stands for).
    nv: &'s mut [u32],
    /// Approximate external degree of a variable; weighted size of an element.
    degree: &'s mut [u32],
    /// Marks: `w[e] - wflg` is |Le \ Lme| during a step; equal to a mark for list comparisons.
    w: &'s mut [u32],
    /// VAR, LME, ELEM, MERGED, DEAD or DENSE.
    kind: &'s mut [u32],
    /// First variable of each degree list.
    head: &'s mut [u32],
    /// Next variable in its degree list.
    next: &'s mut [u32],
    /// Previous variable in its degree list.
    last: &'s mut [u32],
    /// First variable of each hash bucket (supervariable detection).
    hhead: &'s mut [u32],
    /// Next variable in its hash bucket.
    hnext: &'s mut [u32],
    /// Hash of each variable's list.
    hval: &'s mut [u32],
    /// Next original variable in a supervariable's member chain.
    mnext: &'s mut [u32],
    /// Last member of each supervariable's chain.
    mtail: &'s mut [u32],
    /// Current mark floor: every `w` entry is below it between steps.
    wflg: u32,
    /// Largest element size seen, bounding `w[e] - wflg`.
    lemax: usize,
    /// Original variables eliminated (or set aside as dense) so far.
    nel: usize,
    /// Lower bound of the smallest non-empty degree list.
    mindeg: usize,
    /// The order being written.
    out: &'p mut [u32],
    /// Entries of `out` written.
    nout: usize,
    /// Garbage collections so far.
    compactions: usize,
    /// Dense variables set aside.
    dense: usize,
}
