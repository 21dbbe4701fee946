//! The E-step's `exp` and `ln` against the standard library's over the
//! ranges that occur, and the log-likelihood EM reports against one
//! computed with `f64::exp`/`f64::ln` from the same model.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

use lfd_core::fastmath;
use lfd_core::gmm::GmmParams;

/// The bound the module derives: truncation < 4.4e-18 plus the rounding
/// of ~16 operations at 2⁻⁵³ each (1.8e-15), doubled for the 2ⁿ scale and
/// the reduction's last ulp: 3e-15 relative.
const EXP_BOUND: f64 = 3e-15;
/// `ln`: the series' truncation < 6e-19 plus ~14 roundings, against the
/// magnitude of `ln x` near 1 where it is smallest — measured absolutely
/// there and relatively elsewhere.
const LN_BOUND: f64 = 3e-15;

#[test]
fn fast_exp_is_within_its_bound() {
    let mut worst: f64 = 0.0;
    // The E-step's range densely, and the whole normal range coarsely.
    let dense = (0..=400_000).map(|i| -40.0 + 40.0 * f64::from(i) / 400_000.0);
    let wide = (0..=200_000).map(|i| -708.0 + 1417.0 * f64::from(i) / 200_000.0);
    for x in dense.chain(wide) {
        let want = x.exp();
        let got = fastmath::exp(x);
        worst = worst.max(((got - want) / want).abs());
        // The fused variant (FMA-compiled kernels use it) keeps the bound.
        let fused = fastmath::exp_with::<true>(x);
        worst = worst.max(((fused - want) / want).abs());
        // In the range, the unclamped variant is `exp` bit for bit.
        assert_eq!(
            fastmath::exp_in_range(x).to_bits(),
            got.to_bits(),
            "x = {x}"
        );
    }
    assert!(worst <= EXP_BOUND, "worst relative error {worst:e}");
    // Exact points and the limits.
    assert_eq!(fastmath::exp(0.0), 1.0);
    assert_eq!(fastmath::exp(-800.0), 0.0);
    assert_eq!(fastmath::exp_with::<true>(-800.0), 0.0);
    assert_eq!(fastmath::exp_with::<false>(-3.7), fastmath::exp(-3.7));
    assert_eq!(fastmath::exp(f64::NEG_INFINITY), 0.0);
    let mut values = vec![-1.0, -2.0, 0.5];
    fastmath::exp_in_place(&mut values);
    assert_eq!(values[1], fastmath::exp(-2.0));
    println!("fast exp: worst relative error {worst:e} (bound {EXP_BOUND:e})");
}

#[test]
fn fast_ln_is_within_its_bound() {
    let mut worst: f64 = 0.0;
    // The E-step asks ln of sums in [1, K]; check [1e-300, 1e300].
    for i in 0..=600_000 {
        let x = 10f64.powf(-300.0 + 600.0 * f64::from(i) / 600_000.0);
        let want = x.ln();
        let got = fastmath::ln(x);
        let scale = want.abs().max(1.0);
        worst = worst.max((got - want).abs() / scale);
    }
    for i in 0..=100_000 {
        let x = 1.0 + 63.0 * f64::from(i) / 100_000.0;
        worst = worst.max((fastmath::ln(x) - x.ln()).abs() / x.ln().abs().max(1.0));
    }
    assert!(worst <= LN_BOUND, "worst error {worst:e}");
    assert_eq!(fastmath::ln(1.0), 0.0);
    println!("fast ln: worst error {worst:e} (bound {LN_BOUND:e})");
}

#[test]
fn em_log_likelihood_matches_the_exact_one() {
    // Three noisy arcs in (t, x, y), K = 6: the log-likelihood EM reports
    // for its final model against logsumexp with f64::exp and f64::ln.
    let mut data = Vec::new();
    let mut seed = 99u64;
    let mut noise = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    for demo in 0..3 {
        for i in 0..200 {
            let t = f64::from(i) / 199.0;
            let a = 3.0 * t + 0.1 * f64::from(demo);
            data.extend([t, a.cos() + 0.02 * noise(), a.sin() + 0.02 * noise()]);
        }
    }
    let fit = GmmParams::new(6).fit(&data, 3).unwrap();
    let exact = exact_mean_log_likelihood(&fit.model, &data, 3);
    // Per point the fast ln and exps err ≤ ~1e-14 of O(1) values; the mean
    // keeps that: 1e-12 is the derived bound, far inside the 1e-9.
    assert!(
        (fit.log_likelihood - exact).abs() < 1e-12,
        "{} vs {exact}",
        fit.log_likelihood
    );
}

fn exact_mean_log_likelihood(model: &lfd_core::gmm::Gmm, data: &[f64], dim: usize) -> f64 {
    use lfd_core::nalgebra::DVector;
    let mut total = 0.0;
    for x in data.chunks_exact(dim) {
        let x = DVector::from_column_slice(x);
        let logs: Vec<f64> = model
            .components()
            .iter()
            .map(|c| {
                let chol = c.covariance.clone().cholesky().unwrap();
                let d = &x - &c.mean;
                let z = chol.l().solve_lower_triangular(&d).unwrap();
                let log_det = 2.0 * chol.l().diagonal().iter().map(|v| v.ln()).sum::<f64>();
                c.weight.ln()
                    - 0.5 * (dim as f64 * (2.0 * std::f64::consts::PI).ln() + log_det)
                    - 0.5 * z.norm_squared()
            })
            .collect();
        let max = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        total += max + logs.iter().map(|l| (l - max).exp()).sum::<f64>().ln();
    }
    total / (data.len() / dim) as f64
}
