//! Gaussian mixture models fitted by expectation–maximisation: full
//! covariances, k-means++ initialisation from a seeded RNG, covariance
//! regularisation, log-sum-exp numerics, re-seeding of empty components,
//! warm starts, per-iteration snapshots and BIC model selection.
//!
//! Data are flat row-major `(N × dim)` buffers (e.g. `(t, x, y)` rows from
//! [`crate::trajectory::time_position_rows`]). The E- and M-steps walk them
//! without allocating per sample; nalgebra is used per component (K small).
//!
//! ```
//! use lfd_core::gmm::GmmParams;
//! let data = [0.0, 0.1, 0.2, 10.0, 10.1, 10.2];
//! let fit = GmmParams::new(2).fit(&data, 1).unwrap(); // flat data, dimension 1
//! assert_eq!(fit.model.k(), 2);
//! let rows = lfd_core::trajectory::Rows::new(data.to_vec(), 1).unwrap();
//! let fit = GmmParams::new(2).fit_rows(&rows).unwrap(); // the rows know theirs
//! assert_eq!(fit.model.k(), 2);
//! ```

mod em;
mod fused;
mod init;
mod kernels;
mod model;

use em::{Em, Scratch};
pub(crate) use init::kmeans;
use init::time_slices;
use kernels::{e_step_kernel, m_step_kernel};
pub use model::*;

use rand::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};

pub(crate) const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// Hyper-parameters of an EM fit; checked by [`GmmParams::check`] before any
/// work is done.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct GmmParams {
    /// Number of components K ≥ 1.
    pub k: usize,
    /// Convergence threshold on the change of the mean log-likelihood per
    /// sample between iterations (scikit-learn's `tol`).
    pub tolerance: f64,
    /// Upper bound on EM iterations.
    pub max_iterations: usize,
    /// Added to every covariance diagonal (scikit-learn's `reg_covar`).
    pub regularization: f64,
    /// Seed of the k-means++ RNG: same seed, same model, on every platform.
    pub seed: u64,
    /// Upper bound on Lloyd iterations of the k-means initialisation.
    pub kmeans_iterations: usize,
    /// Keep the model after every iteration (for stepping through EM).
    pub record_snapshots: bool,
    /// How EM starts (files from before this option start by k-means).
    #[serde(default)]
    pub init: GmmInit,
}

/// The start of EM.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GmmInit {
    /// k-means++ seeding, then Lloyd's k-means (scikit-learn's default).
    #[default]
    KMeans,
    /// K equal slices of the first dimension (time, for trajectories), each
    /// slice's points one component's (pbdlib's `init_GMM_timeBased`).
    TimeSlices,
}

impl Default for GmmParams {
    fn default() -> Self {
        Self::new(3)
    }
}

impl GmmParams {
    /// Defaults as scikit-learn's `GaussianMixture`: tolerance 1e-3, 100
    /// iterations, regularisation 1e-6, seed 0.
    pub fn new(k: usize) -> Self {
        Self {
            k,
            tolerance: 1e-3,
            max_iterations: 100,
            regularization: 1e-6,
            seed: 0,
            kmeans_iterations: 300,
            record_snapshots: false,
            init: GmmInit::KMeans,
        }
    }

    pub fn init(mut self, init: GmmInit) -> Self {
        self.init = init;
        self
    }

    pub fn tolerance(mut self, tolerance: f64) -> Self {
        self.tolerance = tolerance;
        self
    }

    pub fn max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    pub fn regularization(mut self, regularization: f64) -> Self {
        self.regularization = regularization;
        self
    }

    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    pub fn record_snapshots(mut self, record: bool) -> Self {
        self.record_snapshots = record;
        self
    }

    fn validate(&self) -> Result<()> {
        self.check()
    }

    /// Rejects parameters no fit could use.
    pub fn check(&self) -> Result<()> {
        if self.k == 0 {
            return Err(Error::below("k", self.k, 1));
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(Error::below("tolerance", self.tolerance, 0.0));
        }
        if self.max_iterations == 0 {
            return Err(Error::below("max_iterations", self.max_iterations, 1));
        }
        if !(self.regularization.is_finite() && self.regularization >= 0.0) {
            return Err(Error::below("regularization", self.regularization, 0.0));
        }
        Ok(())
    }

    /// Fits a GMM to a data set (e.g. [`crate::trajectory::time_position_rows`])
    /// from a k-means++ / k-means start.
    pub fn fit_rows(&self, rows: &crate::trajectory::Rows) -> Result<GmmFit> {
        self.fit(rows, rows.dim())
    }

    /// [`Self::fit_warm`] on a data set.
    pub fn fit_warm_rows(&self, rows: &crate::trajectory::Rows, initial: &Gmm) -> Result<GmmFit> {
        self.fit_warm(rows, rows.dim(), initial)
    }

    /// Fits a GMM to flat `(N × dim)` data from the start [`Self::init`]
    /// names.
    pub fn fit(&self, data: &[f64], dim: usize) -> Result<GmmFit> {
        self.fit_fused(data, dim, true)
    }

    /// [`Self::fit`], with or without the one-pass iteration.
    fn fit_fused(&self, data: &[f64], dim: usize, fuse: bool) -> Result<GmmFit> {
        self.check()?;
        let n = check_data(data, dim, self.k)?;
        let labels = match self.init {
            GmmInit::KMeans => {
                let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(self.seed);
                kmeans(data, dim, self.k, self.kmeans_iterations, &mut rng)
            }
            GmmInit::TimeSlices => time_slices(data, dim, self.k),
        };
        // Responsibilities are component-major (`K × N`).
        let mut resp = vec![0.0; n * self.k];
        for (i, &label) in labels.iter().enumerate() {
            resp[label * n + i] = 1.0;
        }
        let mut em = Em::new(data, dim);
        em.fuse = fuse;
        let initial = em.m_step(&resp, self.regularization);
        self.run(em, initial, resp)
    }

    /// Fits starting from `initial` instead of k-means (the live refit: the
    /// previous model is usually a few EM steps from the new optimum). Falls
    /// back to [`Self::fit`] when `initial` has another K or dimension.
    pub fn fit_warm(&self, data: &[f64], dim: usize, initial: &Gmm) -> Result<GmmFit> {
        if initial.k() != self.k || initial.dim() != dim {
            return self.fit(data, dim);
        }
        self.check()?;
        let n = check_data(data, dim, self.k)?;
        let em = Em::new(data, dim);
        self.run(em, initial.components.clone(), vec![0.0; n * self.k])
    }

    fn run(&self, mut em: Em<'_>, initial: Vec<Component>, mut resp: Vec<f64>) -> Result<GmmFit> {
        let mut components = initial;
        let mut snapshots = Vec::new();
        if self.record_snapshots {
            snapshots.push(Gmm::unchecked(em.dim, components.clone()));
        }
        let mut history = Vec::new();
        let mut converged = false;
        let mut reseeded = 0;
        let mut previous = f64::NEG_INFINITY;
        let mut first_change = None;
        for iteration in 0..self.max_iterations {
            let precomputed = Precomputed::new(&components, self.regularization)?;
            let (ll, mut next) = match em.fused_step(&precomputed, self.regularization) {
                Some(step) => (step.mean_log_likelihood, step.components),
                None => {
                    let ll = em.e_step(&precomputed, &mut resp);
                    (ll, em.m_step(&resp, self.regularization))
                }
            };
            reseeded += em.reseed_empty(&mut next, self.regularization);
            components = next;
            history.push(ll);
            if self.record_snapshots {
                snapshots.push(Gmm::unchecked(em.dim, components.clone()));
            }
            let change = (ll - previous).abs();
            if change < self.tolerance {
                converged = true;
                break;
            }
            if crate::progress::watched() {
                // The first change is from −∞: the second is the first measured.
                let first =
                    *first_change.get_or_insert(if change.is_finite() { change } else { f64::NAN });
                crate::progress::report(em_progress(
                    iteration + 1,
                    self.max_iterations,
                    if first.is_nan() { change } else { first },
                    change,
                    self.tolerance,
                ))?;
                if first.is_nan() {
                    first_change = None;
                }
            }
            previous = ll;
        }
        let precomputed = Precomputed::new(&components, self.regularization)?;
        let log_likelihood = em.log_likelihood(&precomputed, &mut resp);
        if !log_likelihood.is_finite() {
            return Err(Error::numerical(crate::error::NumericalFailure::Overflow(
                "the log-likelihood",
            )));
        }
        Ok(GmmFit {
            iterations: history.len(),
            model: Gmm::unchecked(em.dim, components),
            log_likelihood,
            converged,
            history,
            reseeded,
            snapshots,
        })
    }
}

/// How far EM is: its share of the iteration cap, or — when further — how
/// far the log-likelihood's change has fallen from its first value towards
/// the tolerance, on a log scale (EM's change falls about geometrically).
fn em_progress(iteration: usize, cap: usize, first: f64, change: f64, tolerance: f64) -> f64 {
    let by_count = iteration as f64 / cap.max(1) as f64;
    let span = (first / tolerance).ln();
    let by_change = if span > 0.0 && change > 0.0 {
        (first / change).ln() / span
    } else {
        0.0
    };
    by_count.max(by_change).clamp(0.0, 1.0)
}

fn check_data(data: &[f64], dim: usize, k: usize) -> Result<usize> {
    if dim == 0 {
        return Err(Error::ZeroDimension);
    }
    if data.len() % dim != 0 {
        return Err(Error::ShapeMismatch {
            what: "GMM data",
            len: data.len(),
            count: data.len() / dim,
            dim,
        });
    }
    let n = data.len() / dim;
    if n == 0 {
        return Err(Error::TooFewSamples { needed: 1, got: 0 });
    }
    if k > n {
        return Err(Error::TooManyComponents { k, n });
    }
    ensure_finite("GMM data", data, dim)?;
    Ok(n)
}

validated_serde!(GmmParams);

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};
    use rand::Rng;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    /// With `LFD_PRINT_FINGERPRINTS` set, prints `name`'s fingerprints as
    /// the Rust array to paste (`core/scripts/gmm-fingerprints.sh` runs the
    /// two tests so, on a version whose results are the reference).
    fn print_fingerprints(name: &str, values: &[u64]) {
        #[cfg(not(target_arch = "wasm32"))]
        if std::env::var_os("LFD_PRINT_FINGERPRINTS").is_some() {
            let lines: Vec<String> = values.iter().map(|v| format!("    {v},")).collect();
            println!(
                "const {name}: [u64; {}] = [\n{}\n];",
                values.len(),
                lines.join("\n")
            );
        }
        let _ = (name, values);
    }

    /// FNV-1a of 64-bit words: a fingerprint to hold results to.
    fn fingerprint(words: impl IntoIterator<Item = u64>) -> u64 {
        words.into_iter().fold(0xcbf2_9ce4_8422_2325, |h, w| {
            (h ^ w).wrapping_mul(0x0100_0000_01b3)
        })
    }

    /// Data sets of every kernel's dimension: time-indexed noisy curves (as
    /// the studio's rows), uniform clouds, and one with duplicated points.
    fn data_sets() -> Vec<(Vec<f64>, usize, usize)> {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(2018);
        let mut sets = Vec::new();
        for (dim, k, n) in [
            (1, 3, 500),
            (2, 4, 700),
            (3, 6, 1400),
            (3, 10, 333),
            (4, 5, 900),
            (5, 3, 400),
        ] {
            let curve: Vec<f64> = (0..n)
                .flat_map(|i| {
                    let t = i as f64 / n as f64;
                    (0..dim)
                        .map(|j| match j {
                            0 => t,
                            _ => (3.0 * t * j as f64).sin() * 50.0 + rng.random::<f64>(),
                        })
                        .collect::<Vec<_>>()
                })
                .collect();
            sets.push((curve, dim, k));
            let cloud: Vec<f64> = (0..n * dim)
                .map(|_| rng.random::<f64>() * 1e3 - 5e2)
                .collect();
            sets.push((cloud, dim, k));
        }
        let mut duplicated: Vec<f64> = (0..300).map(|i| f64::from(i / 30)).collect();
        duplicated.extend(std::iter::repeat_n(7.5, 60));
        sets.push((duplicated, 3, 4));
        sets
    }

    /// k-means++ and Lloyd's give, bit for bit, the labels they gave before
    /// their kernels were fused (fingerprints recorded from that version):
    /// the kernels must sum in the same order.
    #[test]
    fn kmeans_labels_are_those_of_the_unfused_kernels() {
        let fingerprints: Vec<u64> = data_sets()
            .iter()
            .map(|(data, dim, k)| {
                let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(0);
                fingerprint(
                    kmeans(data, *dim, *k, 300, &mut rng)
                        .into_iter()
                        .map(|l| l as u64),
                )
            })
            .collect();
        print_fingerprints("RECORDED", &fingerprints);
        assert_eq!(fingerprints, RECORDED);
    }

    /// Hamerly's bound never changes a label: k-means with it and scanning
    /// every point every iteration agree exactly, on the fingerprinted
    /// sets and on sets made to trip it — exact ties on a lattice, every
    /// point the same, coordinates near overflow (squared distances of
    /// 1e300 and ∞) and underflow (squared distances that round to 0),
    /// clusters that touch — in every kernel's dimension and beyond; and
    /// the bound does spare scans (or this would hold by construction).
    #[test]
    fn hamerly_bound_keeps_lloyds_labels() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(29);
        let mut sets: Vec<(Vec<f64>, usize, usize)> = data_sets();
        for dim in 1..=6 {
            let n = 600;
            let lattice: Vec<f64> = (0..n * dim)
                .map(|_| f64::from(rng.random_range(0..6u8)))
                .collect();
            let cloud: Vec<f64> = (0..n * dim).map(|_| rng.random::<f64>() - 0.5).collect();
            let touching: Vec<f64> = (0..n)
                .flat_map(|i| {
                    let side = if i % 2 == 0 { -0.05 } else { 0.05 };
                    (0..dim)
                        .map(|j| if j == 0 { side } else { 0.0 } + 0.1 * (i % 7) as f64 / 7.0)
                        .collect::<Vec<_>>()
                })
                .collect();
            for k in [1, 2, 5, 9] {
                sets.push((lattice.clone(), dim, k));
                sets.push((touching.clone(), dim, k));
                sets.push((vec![3.25; n * dim], dim, k));
                for scale in [1e150, 1e160, 1e-150, 1e-170] {
                    sets.push((cloud.iter().map(|v| v * scale).collect(), dim, k));
                }
            }
        }
        let mut skipped = 0;
        for (data, dim, k) in &sets {
            let run = |skipping| {
                let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
                init::kmeans_skipping(data, *dim, *k, 300, &mut rng, skipping)
            };
            let ((bounded, spared), (scanned, none)) = (run(true), run(false));
            assert_eq!(
                none, 0,
                "dim {dim}, k {k}: nothing is spared without the bound"
            );
            assert_eq!(
                bounded, scanned,
                "dim {dim}, k {k}: the bound changed a label"
            );
            skipped += spared;
        }
        assert!(skipped > 1000, "the bound spared {skipped} blocks");
    }

    /// The EM's fits (log-likelihood, weights, means, covariances), bit for
    /// bit as recorded (since the one-pass iteration of `(t, x, y)` data;
    /// the other dimensions as before the kernels were fused): every compiled
    /// version must sum in the same order. Recorded per arithmetic: the
    /// one-pass iteration fuses its multiply-adds where compiled for FMA
    /// (`FITS_FUSED`), and not elsewhere (`FITS`: the portable kernels, CPUs
    /// without FMA, the page). Recorded per platform: wasm's
    /// `f64::ln` (Rust's libm, in the normalising constants) and glibc's can
    /// differ in the last bit.
    #[test]
    fn em_fits_are_as_recorded() {
        let fingerprints: Vec<u64> = data_sets()
            .iter()
            .map(|(data, dim, k)| {
                let fit = GmmParams::new(*k).fit(data, *dim);
                let bits: Vec<u64> = match fit {
                    Ok(fit) => std::iter::once(fit.log_likelihood)
                        .chain(fit.model.components().iter().flat_map(|c| {
                            std::iter::once(c.weight)
                                .chain(c.mean.iter().copied())
                                .chain(c.covariance.iter().copied())
                        }))
                        .map(f64::to_bits)
                        .collect(),
                    Err(_) => vec![u64::MAX],
                };
                fingerprint(bits)
            })
            .collect();
        if fused::fuses_multiply_adds() {
            print_fingerprints("FITS_FUSED", &fingerprints);
            assert_eq!(fingerprints, FITS_FUSED);
        } else {
            print_fingerprints("FITS", &fingerprints);
            assert_eq!(fingerprints, FITS);
        }
    }

    /// The one-pass iteration of `(t, x, y)` data fits what the two passes
    /// fit: the same iterations, and every parameter within 1e-9 of its
    /// scale. The bound: the one-pass scatter subtracts `count·m mᵀ`, whose
    /// rounding is at most `MOVED_TOO_FAR · ε ≈ 2.2e-10` of the result (a
    /// larger ratio takes the two passes); the sums' own rounding in another
    /// order is `N ε ≈ 3e-13` at N = 1 400; 1e-9 leaves EM's iterations a
    /// factor 4.5 to carry it (they contract towards the fixed point).
    #[test]
    fn the_one_pass_iteration_fits_what_the_two_passes_fit() {
        let mut compared = 0;
        for (data, dim, k) in data_sets().into_iter().filter(|(_, dim, _)| *dim == 3) {
            let params = GmmParams::new(k);
            let (one, two) = match (
                params.fit_fused(&data, dim, true),
                params.fit_fused(&data, dim, false),
            ) {
                (Ok(one), Ok(two)) => (one, two),
                (one, two) => {
                    assert_eq!(one.is_ok(), two.is_ok(), "k = {k}: one fails alone");
                    continue;
                }
            };
            assert_eq!(one.iterations, two.iterations, "k = {k}");
            let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-9 * scale.max(1e-300);
            assert!(
                close(
                    one.log_likelihood,
                    two.log_likelihood,
                    two.log_likelihood.abs()
                ),
                "k = {k}: log-likelihood {} vs {}",
                one.log_likelihood,
                two.log_likelihood
            );
            for (a, b) in one.model.components().iter().zip(two.model.components()) {
                assert!(close(a.weight, b.weight, 1.0), "k = {k}: weights");
                let spread = b.covariance.diagonal().map(f64::sqrt);
                for j in 0..dim {
                    assert!(
                        close(a.mean[j], b.mean[j], spread[j].max(b.mean[j].abs())),
                        "k = {k}: mean {j}: {} vs {}",
                        a.mean[j],
                        b.mean[j]
                    );
                }
                let scale = b.covariance.abs().max();
                for (x, y) in a.covariance.iter().zip(b.covariance.iter()) {
                    assert!(close(*x, *y, scale), "k = {k}: covariance {x} vs {y}");
                }
            }
            compared += 1;
        }
        assert!(compared >= 4, "only {compared} data sets compared");
    }

    /// A mean that moves far beyond its component's spread in one iteration
    /// (a warm start from a model of other data) is refused by the one-pass
    /// iteration, whose scatter would cancel, and the fit takes the two
    /// passes for that iteration: the same fit as without the one pass.
    #[test]
    fn a_mean_that_moves_far_takes_the_two_passes() {
        let data: Vec<f64> = (0..300)
            .flat_map(|i| {
                let t = f64::from(i) / 300.0;
                [t, (6.0 * t).sin(), (4.0 * t).cos()]
            })
            .collect();
        let far = Gmm::new(vec![Component {
            weight: 1.0,
            mean: DVector::from_vec(vec![0.5, 1e9, -1e9]),
            covariance: DMatrix::identity(3, 3) * 1e18,
        }])
        .unwrap();
        let mut em = Em::new(&data, 3);
        let pre = Precomputed::new(far.components(), 1e-6).unwrap();
        assert!(em.fused_step(&pre, 1e-6).is_none());
        let params = GmmParams::new(1);
        let fit = params.fit_warm(&data, 3, &far).unwrap();
        let mean = fit.model.components()[0].mean.clone();
        let expected: Vec<f64> = (0..3)
            .map(|j| data.iter().skip(j).step_by(3).sum::<f64>() / 300.0)
            .collect();
        for j in 0..3 {
            // One component: its mean is the data's, to the sums' rounding.
            assert!(
                (mean[j] - expected[j]).abs() < 1e-12,
                "{mean} vs {expected:?}"
            );
        }
    }

    #[cfg(not(target_arch = "wasm32"))]
    const FITS: [u64; 13] = [
        18271168855144297203,
        6695171915584062250,
        17688233765779249868,
        6199953431973880218,
        4068575597564668354,
        16621830964867389592,
        1186632828514239174,
        1144631589891121774,
        12529836571939501782,
        12206399675626117448,
        15624179871471620277,
        10929049708524450540,
        753456887204126165,
    ];

    /// [`FITS`] where the one-pass iteration fuses its multiply-adds (x86-64
    /// with FMA): the `(t, x, y)` sets differ in the last bits.
    #[cfg(not(target_arch = "wasm32"))]
    const FITS_FUSED: [u64; 13] = [
        18271168855144297203,
        6695171915584062250,
        17688233765779249868,
        6199953431973880218,
        12813720907138549650,
        17033399011939459610,
        15075322960393534505,
        3748417072639583264,
        12529836571939501782,
        12206399675626117448,
        15624179871471620277,
        10929049708524450540,
        15784593727177713047,
    ];

    /// Not used: wasm's kernels do not fuse (no FMA in `simd128`).
    #[cfg(target_arch = "wasm32")]
    const FITS_FUSED: [u64; 13] = FITS;

    #[cfg(target_arch = "wasm32")]
    const FITS: [u64; 13] = [
        17203446513676102497,
        6695171915584062250,
        2752036182724058001,
        2301790520557590553,
        9487849463825579457,
        3403706004052883031,
        13129523234830801154,
        15256552559508056151,
        10224816716819837064,
        5405255195401352654,
        5877219648396883235,
        10929049708524450540,
        373309457519801609,
    ];

    const RECORDED: [u64; 13] = [
        5223381048493024706,
        6093327092653811709,
        18107759482867637137,
        6074559475857714333,
        6813916069252418949,
        12947325843129981910,
        12128098602706996769,
        139923731290885186,
        14325383669118371872,
        2754857420723161711,
        15270018084558757723,
        16900485128351845532,
        13253218580543275747,
    ];
}
