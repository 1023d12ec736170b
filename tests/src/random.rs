//! Deterministic random test graphs sampled from the generative model (10).
//!
//! The random numbers and samplers are those of [`sesync_std::gen`] (SplitMix64, Box-Muller, Best-
//! Fisher von Mises, Algorithm 4 for the isotropic Langevin distribution), so a graph depends only on
//! its [`Spec`] and is the same on every platform.
//!
//! Algorithm of [`generate`], in the order random numbers are drawn from one `SplitMix64::new(seed)`:
//! 1. ground truth: for k = 0..n, a Haar-uniform rotation then d Gaussians times
//!    `translation_scale` for t_k;
//! 2. a spanning tree: [`Tree::Chain`] is (k-1, k); [`Tree::Random`] attaches each vertex k >= 1 of
//!    a random permutation (Fisher-Yates) to a uniformly chosen earlier vertex of that permutation;
//! 3. `extra_edges` more pairs: uniform pairs i != j; without `parallel_edges` a pair already
//!    present (in either orientation) is redrawn, and the count is capped at the number of pairs left;
//! 4. each edge's orientation is flipped with probability 1/2 (one uniform), the edge list is
//!    shuffled (Fisher-Yates), then per edge in final order: weights (with `weight_spread` > 0 each
//!    weight is multiplied by exp(spread (2u - 1)), kappa first), then the measurement noise of (10)
//!    ([`sesync_std::gen::measure`]).

use sesync_core::graph::{Edge, Graph};
use sesync_std::gen::{measure, sample_uniform_rotation, Frame, SplitMix64};

/// Shape of the spanning tree that keeps the graph connected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tree {
    /// The path 0 - 1 - ... - (n-1) (odometry).
    Chain,
    /// A random recursive tree over a random vertex order.
    Random,
}

/// Everything that determines a random graph.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    /// Dimension, 2 or 3.
    pub d: usize,
    /// Number of poses (>= 2).
    pub n: usize,
    /// Edges beyond the n - 1 of the spanning tree.
    pub extra_edges: usize,
    /// Rotational concentration: the weight written on each edge (times the spread factor).
    pub kappa: f64,
    /// Translational precision: the weight written on each edge (times the spread factor).
    pub tau: f64,
    /// Sample rotation noise Langevin(I, kappa_e) (false: exact rotations).
    pub rotation_noise: bool,
    /// Sample translation noise N(0, I / tau_e) (false: exact translations).
    pub translation_noise: bool,
    /// Per-edge weight heterogeneity: each weight is multiplied by exp(spread (2u - 1)); 0 keeps
    /// every edge at exactly `kappa` and `tau`.
    pub weight_spread: f64,
    /// Allow the extra edges to repeat a pair (either orientation) already in the graph.
    pub parallel_edges: bool,
    /// Spanning tree shape.
    pub tree: Tree,
    /// Ground-truth translations are N(0, scale^2 I).
    pub translation_scale: f64,
    /// Seed.
    pub seed: u64,
}

impl Spec {
    /// A noisy graph with a random tree, uniform weights and unit translation scale.
    pub fn new(d: usize, n: usize, extra_edges: usize, kappa: f64, tau: f64, seed: u64) -> Self {
        Spec {
            d,
            n,
            extra_edges,
            kappa,
            tau,
            rotation_noise: true,
            translation_noise: true,
            weight_spread: 0.0,
            parallel_edges: false,
            tree: Tree::Random,
            translation_scale: 1.0,
            seed,
        }
    }
}

/// A generated graph with its ground truth.
#[derive(Clone, Debug, PartialEq)]
pub struct RandomGraph {
    /// Dimension.
    pub d: usize,
    /// Number of poses.
    pub n: usize,
    /// Measurements (dense vertex indices).
    pub edges: Vec<Edge>,
    /// Ground-truth poses.
    pub truth: Vec<Frame>,
}

impl RandomGraph {
    /// The validated solver view (ids are the dense indices, no initial guess).
    pub fn graph(&self) -> Graph<'_> {
        Graph::new(self.d, self.n, &self.edges, &[], &[]).expect("generated graphs are valid")
    }

    /// Ground-truth rotations.
    pub fn truth_rotations(&self) -> Vec<[f64; 9]> {
        self.truth.iter().map(|p| p.r).collect()
    }
}

/// `random_graph(d, n, extra_edges, kappa, tau, seed, parallel_edges)`: a random tree plus extra
/// edges with noise from (10). `kappa = f64::INFINITY` (resp. `tau`) means exact rotations (resp.
/// translations), the edges then carrying weight 1 for that component.
pub fn random_graph(
    d: usize,
    n: usize,
    extra_edges: usize,
    kappa: f64,
    tau: f64,
    seed: u64,
    parallel_edges: bool,
) -> RandomGraph {
    let mut spec = Spec::new(d, n, extra_edges, kappa, tau, seed);
    spec.parallel_edges = parallel_edges;
    if kappa == f64::INFINITY {
        spec.kappa = 1.0;
        spec.rotation_noise = false;
    }
    if tau == f64::INFINITY {
        spec.tau = 1.0;
        spec.translation_noise = false;
    }
    generate(&spec)
}

/// The same graph without any noise (weights as given).
pub fn noise_free_graph(
    d: usize,
    n: usize,
    extra_edges: usize,
    kappa: f64,
    tau: f64,
    seed: u64,
) -> RandomGraph {
    let mut spec = Spec::new(d, n, extra_edges, kappa, tau, seed);
    spec.rotation_noise = false;
    spec.translation_noise = false;
    generate(&spec)
}

fn shuffle<T>(rng: &mut SplitMix64, v: &mut [T]) {
    for k in (1..v.len()).rev() {
        let j = rng.below(k as u64 + 1) as usize;
        v.swap(k, j);
    }
}

/// Generate the graph described by `spec` (see the module documentation for the algorithm).
pub fn generate(spec: &Spec) -> RandomGraph {
    let (d, n) = (spec.d, spec.n);
    assert!(d == 2 || d == 3, "d must be 2 or 3");
    assert!(n >= 2, "need at least two poses");
    assert!(
        spec.kappa > 0.0 && spec.kappa.is_finite(),
        "kappa weight must be finite > 0"
    );
    assert!(
        spec.tau > 0.0 && spec.tau.is_finite(),
        "tau weight must be finite > 0"
    );
    let mut rng = SplitMix64::new(spec.seed);

    let truth: Vec<Frame> = (0..n)
        .map(|_| {
            let r = sample_uniform_rotation(&mut rng, d);
            let mut t = [0.0; 3];
            for tk in t.iter_mut().take(d) {
                *tk = spec.translation_scale * rng.gaussian();
            }
            Frame { r, t }
        })
        .collect();

    let mut pairs: Vec<(usize, usize)> = Vec::with_capacity(n - 1 + spec.extra_edges);
    match spec.tree {
        Tree::Chain => pairs.extend((1..n).map(|k| (k - 1, k))),
        Tree::Random => {
            let mut order: Vec<usize> = (0..n).collect();
            shuffle(&mut rng, &mut order);
            for k in 1..n {
                let parent = order[rng.below(k as u64) as usize];
                pairs.push((parent, order[k]));
            }
        }
    }
    let mut present = std::collections::HashSet::new();
    for &(a, b) in &pairs {
        present.insert((a.min(b), a.max(b)));
    }
    let max_pairs = n * (n - 1) / 2;
    let extra = if spec.parallel_edges {
        spec.extra_edges
    } else {
        spec.extra_edges.min(max_pairs - present.len())
    };
    for _ in 0..extra {
        loop {
            let a = rng.below(n as u64) as usize;
            let b = rng.below(n as u64) as usize;
            if a == b {
                continue;
            }
            let key = (a.min(b), a.max(b));
            if !spec.parallel_edges && present.contains(&key) {
                continue;
            }
            present.insert(key);
            pairs.push((a, b));
            break;
        }
    }
    for p in pairs.iter_mut() {
        if rng.uniform() < 0.5 {
            *p = (p.1, p.0);
        }
    }
    shuffle(&mut rng, &mut pairs);

    let edges = pairs
        .iter()
        .map(|&(i, j)| {
            let (mut kappa, mut tau) = (spec.kappa, spec.tau);
            if spec.weight_spread > 0.0 {
                kappa *= (spec.weight_spread * (2.0 * rng.uniform() - 1.0)).exp();
                tau *= (spec.weight_spread * (2.0 * rng.uniform() - 1.0)).exp();
            }
            let kn = if spec.rotation_noise {
                kappa
            } else {
                f64::INFINITY
            };
            let tn = if spec.translation_noise {
                tau
            } else {
                f64::INFINITY
            };
            let (r, t) = measure(&mut rng, d, &truth[i], &truth[j], kn, tn);
            Edge::new(d, i as u32, j as u32, &r, t, kappa, tau)
        })
        .collect();
    RandomGraph { d, n, edges, truth }
}

/// The measurement of the reversed edge j -> i: x_ji = x_ij^-1, i.e. R_ji = R_ij^T and
/// t_ji = -R_ij^T t_ij, with the same weights.
pub fn reversed(d: usize, e: &Edge) -> Edge {
    let rm = e.rotation(d);
    let mut r = [0.0; 9];
    let mut t = [0.0; 3];
    for a in 0..d {
        for b in 0..d {
            r[b * d + a] = rm[a * d + b];
        }
        t[a] = -(0..d).map(|k| rm[a * d + k] * e.t[k]).sum::<f64>();
    }
    Edge::new(d, e.j, e.i, &r, t, e.kappa, e.tau)
}

/// The same problem with vertex k renamed `perm[k]`, the edges listed in the order `order` (edge
/// `order[q]` becomes edge q), and edge q reversed ([`reversed`]) where `flip[q]`.
pub fn relabelled(g: &RandomGraph, perm: &[usize], order: &[usize], flip: &[bool]) -> RandomGraph {
    assert_eq!(perm.len(), g.n);
    assert_eq!(order.len(), g.edges.len());
    let edges = order
        .iter()
        .zip(flip)
        .map(|(&q, &f)| {
            let e = g.edges[q];
            let e = Edge {
                i: perm[e.i as usize] as u32,
                j: perm[e.j as usize] as u32,
                ..e
            };
            if f {
                reversed(g.d, &e)
            } else {
                e
            }
        })
        .collect();
    let mut truth = g.truth.clone();
    for (k, &p) in perm.iter().enumerate() {
        truth[p] = g.truth[k];
    }
    RandomGraph {
        d: g.d,
        n: g.n,
        edges,
        truth,
    }
}

/// The disjoint union of `a` and `b` (b's vertices numbered after a's): a disconnected graph.
pub fn disjoint_union(a: &RandomGraph, b: &RandomGraph) -> RandomGraph {
    assert_eq!(a.d, b.d);
    let shift = a.n as u32;
    let mut edges = a.edges.clone();
    edges.extend(b.edges.iter().map(|e| Edge {
        i: e.i + shift,
        j: e.j + shift,
        ..*e
    }));
    let mut truth = a.truth.clone();
    truth.extend_from_slice(&b.truth);
    RandomGraph {
        d: a.d,
        n: a.n + b.n,
        edges,
        truth,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_connected_and_counted() {
        for d in [2, 3] {
            for parallel in [false, true] {
                let g = random_graph(d, 12, 9, 10.0, 20.0, 99, parallel);
                assert_eq!(g, random_graph(d, 12, 9, 10.0, 20.0, 99, parallel));
                assert_ne!(g, random_graph(d, 12, 9, 10.0, 20.0, 100, parallel));
                assert_eq!(g.edges.len(), 11 + 9);
                let graph = g.graph();
                let mut parent = vec![0u32; 12];
                let mut label = vec![0u32; 12];
                let c = sesync_core::graph::connected_components(&graph, &mut parent, &mut label)
                    .unwrap();
                assert_eq!(c, 1);
                if !parallel {
                    let mut seen = std::collections::HashSet::new();
                    for e in &g.edges {
                        assert!(seen.insert((e.i.min(e.j), e.i.max(e.j))));
                    }
                }
            }
        }
        // Extra edges are capped at the complete graph without parallel edges.
        let g = random_graph(3, 5, 100, 1.0, 1.0, 1, false);
        assert_eq!(g.edges.len(), 10);
    }

    #[test]
    fn reversing_twice_is_the_identity_and_relabelling_keeps_the_truth_consistent() {
        for d in [2, 3] {
            let g = random_graph(d, 6, 4, f64::INFINITY, f64::INFINITY, 3, false);
            for e in &g.edges {
                let back = reversed(d, &reversed(d, e));
                assert_eq!((back.i, back.j), (e.i, e.j));
                let (rb, re) = (back.rotation(d), e.rotation(d));
                for (a, b) in rb.iter().zip(&re).chain(back.t.iter().zip(&e.t)) {
                    assert!((a - b).abs() < 1e-13);
                }
            }
            let m = g.edges.len();
            let perm = [3, 0, 5, 1, 4, 2];
            let order: Vec<usize> = (0..m).rev().collect();
            let flip: Vec<bool> = (0..m).map(|q| q % 2 == 0).collect();
            let h = relabelled(&g, &perm, &order, &flip);
            // Exact measurements stay exact for the relabelled truth.
            assert!(crate::dense::objective_11(d, &h.edges, &h.truth) < 1e-24);
            assert!(crate::dense::objective_11(d, &g.edges, &g.truth) < 1e-24);
        }
    }

    #[test]
    fn noise_free_measurements_match_truth() {
        let g = random_graph(3, 8, 6, f64::INFINITY, f64::INFINITY, 4, true);
        for e in &g.edges {
            assert_eq!((e.kappa, e.tau), (1.0, 1.0));
            let (xi, xj) = (&g.truth[e.i as usize], &g.truth[e.j as usize]);
            let rij = sesync_std::gen::mat_tmul(3, &xi.r, &xj.r);
            for (a, b) in rij.iter().zip(&e.rotation(3)) {
                assert!((a - b).abs() < 1e-14);
            }
        }
    }
}
