//! The oracles against each other on the paper's cube and on random graphs: the dense data matrices,
//! the interior-point SDP solution of Problem 7 and its certified bounds.

use sesync_std::gen::{cube, CubeParams, Orientation};
use sesync_tests::dense;
use sesync_tests::random::{generate, Spec};
use sesync_tests::sdp::{solve_sdp, SdpOptions};

/// Certified accuracy of the SDP on ~15-pose 3D problems at the paper's default noise
/// (kappa = 16.67, tau = 75): the bracket [lower_bound, upper_bound] around p*_SDP.
#[test]
fn sdp_accuracy_on_15_pose_3d_problems() {
    let mut worst: f64 = 0.0;
    for seed in 0..4 {
        let mut spec = Spec::new(3, 15, 15, 16.67, 75.0, seed);
        spec.translation_scale = 3.0;
        let g = generate(&spec);
        let q = dense::q_tilde(3, g.n, &g.edges);
        let t0 = std::time::Instant::now();
        let s = solve_sdp(3, &q, &SdpOptions::default());
        let secs = t0.elapsed().as_secs_f64();
        let ev = &s.z_eigenvalues;
        let rel = |x: f64| (x - s.upper_bound).abs() / s.upper_bound;
        println!(
            "seed {seed}: {:?} in {} iterations ({secs:.1} s): p*_SDP in [{:.15e}, {:.15e}] \
             (certified relative bracket {:.1e}); solver alone: primal tr(QZ) off by {:.1e}, \
             dual tr(Lambda) off by {:.1e} (relative); lambda_min(Q - Lambda) = {:.1e}, \
             lambda_min(Z) = {:.1e}, eig(Z)[2..5] = {:.3e} {:.1e} {:.1e}; {} BCD sweeps",
            s.status,
            s.iterations,
            s.lower_bound,
            s.upper_bound,
            s.relative_bracket(),
            rel(s.value),
            rel(s.dual_value),
            s.dual_slack_min_eig,
            s.z_min_eig,
            ev[2],
            ev[3],
            ev[4],
            s.refine_sweeps,
        );
        assert!(s.solved());
        assert_eq!(s.rank(1e-6), 3);
        assert!(s.lower_bound <= s.upper_bound);
        worst = worst.max(s.relative_bracket());
    }
    println!("worst certified relative bracket: {worst:.2e}");
    assert!(worst < 1e-10, "{worst}");
}

/// The cube of Section 6.1 (s = 2 in 3D, s = 3 in 2D) at the paper's noise: the two dense Q~
/// constructions agree, the relaxation is exact (rank d) and the rounded solution is certified.
#[test]
fn cube_relaxation_is_exact_at_paper_noise() {
    for (d, side) in [(3usize, 2usize), (2, 4)] {
        for seed in 0..3 {
            let mut p = CubeParams::new(d, side, seed);
            p.p_lc = 0.5;
            p.orientation = Orientation::Random;
            let c = cube(&p);
            let q1 = dense::q_tilde_pinv(d, c.n, &c.edges);
            let q2 = dense::q_tilde_projector(d, c.n, &c.edges);
            assert!(dense::rel_diff(&q1, &q2) < 1e-10);
            let s = solve_sdp(d, &q1, &SdpOptions::default());
            assert!(s.solved(), "{:?}", s.status);
            assert_eq!(s.rank(1e-6), d);
            assert!(s.relative_bracket() < 1e-10, "{}", s.relative_bracket());
            // The certificate of the rounded solution: C = Q - SymBlockDiag(Q R^T R) is PSD.
            let r = dense::rotation_block_row(d, &s.rounded);
            let cmat = dense::certificate_matrix(d, &q1, &r);
            let ev = dense::eigenvalues(&cmat);
            assert!(ev[0] > -1e-7 * q1.norm(), "{}", ev[0]);
            // And its translations give the global optimum of Problem 1.
            let t = dense::optimal_translations(d, c.n, &c.edges, &s.rounded);
            let f = dense::objective_11(d, &c.edges, &dense::poses(&s.rounded, &t));
            assert!((f - s.upper_bound).abs() <= 1e-9 * f);
            let ft = dense::objective_11(
                d,
                &c.edges,
                &dense::poses(
                    &c.truth.iter().map(|x| x.r).collect::<Vec<_>>(),
                    &dense::optimal_translations(
                        d,
                        c.n,
                        &c.edges,
                        &c.truth.iter().map(|x| x.r).collect::<Vec<_>>(),
                    ),
                ),
            );
            assert!(ft >= s.lower_bound);
        }
    }
}

/// At very high rotational noise the relaxation can fail to be exact; whatever happens, the
/// certified bracket must still contain the rounded value and the truth's value must be above the
/// lower bound.
#[test]
fn bounds_hold_at_high_noise() {
    for seed in 0..3 {
        let mut spec = Spec::new(2, 10, 20, 0.3, 5.0, 100 + seed);
        spec.weight_spread = 1.0;
        let g = generate(&spec);
        let q = dense::q_tilde(2, g.n, &g.edges);
        let s = solve_sdp(2, &q, &SdpOptions::default());
        assert!(s.solved());
        let ft = dense::objective_rotations(&q, 2, &g.truth_rotations());
        assert!(s.lower_bound <= s.upper_bound * (1.0 + 1e-12) + 1e-12);
        assert!(s.check_candidate(ft).gap_to_lower >= 0.0);
        println!(
            "seed {seed}: rank {} (eigs {:.3e} {:.3e} {:.3e}), lb {:.6e}, ub {:.6e}",
            s.rank(1e-6),
            s.z_eigenvalues[1],
            s.z_eigenvalues[2],
            s.z_eigenvalues[3],
            s.lower_bound,
            s.upper_bound
        );
    }
}
