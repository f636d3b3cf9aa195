//! Online dictionary learning (Mairal, Bach, Ponce & Sapiro, JMLR 2010, Algorithms 1–2; the
//! paper's refs \[13\], \[14\]).
//!
//! The codebook minimises the expected Lasso loss `E_x[min_w ½‖x − Dᵀw‖² + λ‖w‖₁]` over
//! unit-norm atoms. Mini-batch t of b descriptors is coded against `D_{t−1}` (exact Lasso,
//! [`crate::Solver::ActiveSet`]), then the sufficient statistics are updated with forgetting
//! factor β_t,
//! `A ← β_t A + (1/b) Σ w wᵀ` (k × k) and `B ← β_t B + (1/b) Σ x wᵀ` (d × k, stored as rows b_j),
//! and [`DictConfig::sweeps`] block-coordinate sweeps (Mairal: one; default two) minimise the
//! surrogate `½ tr(DᵀDA) − tr(DᵀB)` atom by atom:
//! `u_j = d_j + (b_j − D a_j)/A_jj`, `d_j = u_j/‖u_j‖` (the exact minimiser of the surrogate
//! in d_j on the unit sphere). An atom with `A_jj` below [`DictConfig::resample_threshold`]
//! has not been used recently and is replaced by a descriptor of the current batch (drawn at
//! random as SPAMS does, or the worst-coded first, see [`ResampleRule`]; distinct descriptors
//! for distinct atoms, plus 1 % noise), but only once
//! [`DictConfig::resample_warmup`] descriptors have been seen: early on an atom is unused
//! merely because few descriptors were coded, and replacing it would discard the initial
//! atom for a single batch's sample. The default β_t is SPAMS `trainDL`'s schedule
//! ([`spams_forgetting_factor`], Mairal 2010 §3.4.3's down-weighting of the first, poorly
//! coded batches); a fixed β can be chosen instead. [`DictionaryLearner::fit`] shuffles the
//! descriptors (as SPAMS does): descriptors of one depth image are strongly correlated, and
//! batches taken in file order bias the statistics towards the last images seen.
//!
//! Memory is `O(k² + kd)` whatever the number of descriptors, so [`DictionaryLearner::partial_fit`]
//! can stream a training set larger than memory.
//!
//! `A` and `B` are stored scaled by `1/s` with a running scalar `s = Π β`, so forgetting costs
//! O(1) instead of O(k²); the sweep only needs ratios `b_j/A_jj` and `a_j/A_jj`, in which `s`
//! cancels.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use rand::SeedableRng;
use rand::seq::{IndexedRandom, SliceRandom};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::codebook::Codebook;
use crate::codes::Codes;
use crate::error::{Error, Result, check_rows};
use crate::lasso::{Encoder, LassoConfig, Solver};
use matrix::MatrixView;

/// Configuration of online dictionary learning.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DictConfig {
    /// Codebook size k (default 1024, ScSPM's codebook size).
    pub n_atoms: usize,
    /// Lasso λ in `½‖x − Dᵀw‖² + λ‖w‖₁` (see [`LassoConfig::lambda`] for other conventions).
    pub lambda: f32,
    /// Descriptors per mini-batch b.
    pub batch_size: usize,
    /// Fixed forgetting factor β in (0, 1]; `None` uses SPAMS' schedule
    /// ([`spams_forgetting_factor`]).
    pub forgetting_factor: Option<f64>,
    /// Passes over the data in [`DictionaryLearner::fit`].
    pub n_passes: usize,
    /// Seed of initialisation, shuffling and atom resampling.
    pub seed: u64,
    /// Shuffle the descriptors before each pass of `fit` (keep it on for descriptors stored
    /// image by image; `partial_fit` callers should feed shuffled batches).
    pub shuffle: bool,
    /// Non-negative codes (`w ≥ 0`).
    pub non_negative: bool,
    /// Relative duality-gap tolerance of the coding step.
    pub tol: f64,
    /// Iteration cap of the coding step.
    pub max_iter: usize,
    /// Block-coordinate sweeps over the atoms per mini-batch. Mairal et al. use one; two
    /// minimise the surrogate more accurately and gave a lower held-out objective in our
    /// measurements (see BENCHMARKS.md) for a small cost.
    pub sweeps: usize,
    /// Atoms with `A_jj` below this are resampled from the data (scikit-learn and SPAMS use 1e-6).
    pub resample_threshold: f64,
    /// Descriptors that must have been seen before an unused atom is resampled; until then it
    /// is left as it is (SPAMS `trainDL`: 10 000).
    pub resample_warmup: usize,
    /// Which descriptors of the mini-batch replace unused atoms.
    pub resample_rule: ResampleRule,
}

/// Replacement rule for unused atoms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ResampleRule {
    /// Distinct descriptors of the batch drawn uniformly (SPAMS `trainDL`'s rule).
    Random,
    /// The batch's worst-coded descriptors first (largest Lasso objective; the K-SVD rule).
    WorstCoded,
}

impl Default for DictConfig {
    fn default() -> Self {
        Self {
            n_atoms: 1024,
            lambda: 0.15,
            batch_size: 256,
            forgetting_factor: None,
            n_passes: 1,
            seed: 0,
            shuffle: true,
            non_negative: false,
            tol: 1e-6,
            max_iter: 1000,
            resample_threshold: 1e-6,
            resample_warmup: 10_000,
            resample_rule: ResampleRule::Random,
            sweeps: 2,
        }
    }
}

impl DictConfig {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<()> {
        if self.n_atoms == 0 {
            return Err(Error::invalid("n_atoms", self.n_atoms, "≥ 1"));
        }
        if self.batch_size == 0 {
            return Err(Error::invalid("batch_size", self.batch_size, "≥ 1"));
        }
        if self.sweeps == 0 {
            return Err(Error::invalid("sweeps", self.sweeps, "≥ 1"));
        }
        if self.n_passes == 0 {
            return Err(Error::invalid("n_passes", self.n_passes, "≥ 1"));
        }
        if let Some(b) = self.forgetting_factor
            && !(b > 0.0 && b <= 1.0)
        {
            return Err(Error::invalid("forgetting_factor", b, "in (0, 1]"));
        }
        if !(self.resample_threshold >= 0.0 && self.resample_threshold.is_finite()) {
            return Err(Error::invalid(
                "resample_threshold",
                self.resample_threshold,
                "finite and ≥ 0",
            ));
        }
        self.lasso_config().validate()
    }

    /// The coding configuration used for the mini-batches and by `transform`.
    pub fn lasso_config(&self) -> LassoConfig {
        LassoConfig {
            lambda: self.lambda,
            solver: Solver::ActiveSet,
            tol: self.tol,
            max_iter: self.max_iter,
            non_negative: self.non_negative,
            batch_size: 64,
        }
    }
}

/// Online dictionary learner; see the module documentation.
pub struct DictionaryLearner {
    cfg: DictConfig,
    codebook: Option<Codebook>,
    /// `A / s`, k × k.
    a: Vec<f32>,
    /// `B / s`, row j is `b_j` (k × d).
    b: Vec<f32>,
    s: f64,
    step: usize,
    rng: ChaCha8Rng,
    batch_costs: Vec<f64>,
    n_resampled: usize,
    /// Descriptors seen since initialisation.
    n_seen: usize,
}

impl DictionaryLearner {
    /// A learner that initialises its codebook from data samples on the first batch.
    pub fn new(cfg: DictConfig) -> Result<Self> {
        cfg.validate()?;
        let rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        Ok(Self {
            cfg,
            codebook: None,
            a: Vec::new(),
            b: Vec::new(),
            s: 1.0,
            step: 0,
            rng,
            batch_costs: Vec::new(),
            n_resampled: 0,
            n_seen: 0,
        })
    }

    /// A learner starting from a given codebook (`n_atoms` must equal its k).
    pub fn with_init(cfg: DictConfig, init: Codebook) -> Result<Self> {
        if init.k != cfg.n_atoms {
            return Err(Error::DimensionMismatch {
                what: "initial codebook atoms vs n_atoms",
                got: init.k,
                expected: cfg.n_atoms,
            });
        }
        let mut me = Self::new(cfg)?;
        me.reset_statistics(init);
        Ok(me)
    }

    fn reset_statistics(&mut self, cb: Codebook) {
        let (k, d) = (cb.k, cb.d);
        self.a = vec![0.0; k * k];
        self.b = vec![0.0; k * d];
        self.s = 1.0;
        self.step = 0;
        self.n_seen = 0;
        self.codebook = Some(cb);
    }

    /// The configuration.
    pub fn config(&self) -> &DictConfig {
        &self.cfg
    }

    /// The current codebook.
    pub fn codebook(&self) -> Result<&Codebook> {
        self.codebook.as_ref().ok_or(Error::NotFitted)
    }

    /// Mean Lasso objective of each mini-batch seen so far, measured when it was coded (before
    /// the dictionary update it caused).
    pub fn batch_costs(&self) -> &[f64] {
        &self.batch_costs
    }

    /// Number of atom resamplings so far.
    pub fn n_resampled(&self) -> usize {
        self.n_resampled
    }

    /// Mini-batches processed since initialisation.
    pub fn n_steps(&self) -> usize {
        self.step
    }

    /// Learns a codebook from the rows of `x` (n descriptors of length d) with `n_passes`
    /// passes. Starts from the current codebook (the one given to [`Self::with_init`] or learned
    /// by an earlier call), otherwise from `n_atoms` descriptors drawn without replacement
    /// (seeded); the statistics A, B and the forgetting schedule restart either way.
    pub fn fit(&mut self, x: MatrixView<'_>) -> Result<&Codebook> {
        let d = x.cols();
        let x = x.as_slice();
        let n = check_rows("descriptors", x, d)?;
        let init = match self.codebook.take() {
            Some(cb) if cb.d == d => cb,
            Some(cb) => {
                return Err(Error::DimensionMismatch {
                    what: "descriptor dimension vs codebook d",
                    got: d,
                    expected: cb.d,
                });
            }
            None => self.init_from_samples(x, d)?,
        };
        self.reset_statistics(init);
        let bs = self.cfg.batch_size;
        let mut order: Vec<usize> = (0..n).collect();
        let mut batch = Vec::with_capacity(bs * d);
        for _ in 0..self.cfg.n_passes {
            if self.cfg.shuffle {
                order.shuffle(&mut self.rng);
            }
            for chunk in order.chunks(bs) {
                batch.clear();
                for &i in chunk {
                    batch.extend_from_slice(&x[i * d..(i + 1) * d]);
                }
                self.step_batch(&batch, d)?;
            }
        }
        self.codebook()
    }

    /// One online step on a mini-batch (its rows are the descriptors), for streaming training
    /// sets. The first call without an initial codebook initialises it from the batch's rows
    /// (reused with 1 % noise if the batch has fewer than `n_atoms` rows). Returns the batch's
    /// mean objective before the update.
    pub fn partial_fit(&mut self, batch: MatrixView<'_>) -> Result<f64> {
        let d = batch.cols();
        let batch = batch.as_slice();
        check_rows("batch", batch, d)?;
        match &self.codebook {
            None => {
                let init = self.init_from_samples(batch, d)?;
                self.reset_statistics(init);
            }
            Some(cb) if cb.d != d => {
                return Err(Error::DimensionMismatch {
                    what: "batch descriptor dimension vs codebook d",
                    got: d,
                    expected: cb.d,
                });
            }
            Some(_) => {}
        }
        self.step_batch(batch, d)
    }

    /// Codes the rows of `x` (descriptors of the codebook's length d) against the current
    /// codebook with the learner's Lasso settings — the same view [`Self::fit`] takes.
    pub fn transform(&self, x: MatrixView<'_>) -> Result<Codes> {
        let cb = self.codebook()?;
        if x.cols() != cb.d {
            return Err(Error::DimensionMismatch {
                what: "descriptor dimension vs codebook d",
                got: x.cols(),
                expected: cb.d,
            });
        }
        crate::lasso::encode(cb, x.as_slice(), &self.cfg.lasso_config())
    }

    fn init_from_samples(&mut self, x: &[f32], d: usize) -> Result<Codebook> {
        let n = check_rows("descriptors", x, d)?;
        let k = self.cfg.n_atoms;
        // Zero descriptors cannot be atoms.
        let usable: Vec<usize> = (0..n)
            .filter(|&i| x[i * d..(i + 1) * d].iter().any(|&v| v != 0.0))
            .collect();
        if usable.is_empty() {
            return Err(Error::Empty {
                what: "non-zero descriptors to initialise the codebook from",
            });
        }
        let mut atoms = Vec::with_capacity(k * d);
        if usable.len() >= k {
            for &i in usable.choose_multiple(&mut self.rng, k) {
                atoms.extend_from_slice(&x[i * d..(i + 1) * d]);
            }
        } else {
            for j in 0..k {
                let i = usable[j % usable.len()];
                let row = &x[i * d..(i + 1) * d];
                if j < usable.len() {
                    atoms.extend_from_slice(row);
                } else {
                    let noisy = noisy_copy(row, &mut self.rng);
                    atoms.extend_from_slice(&noisy);
                }
            }
        }
        Codebook::from_unnormalized(k, d, atoms)
    }

    fn step_batch(&mut self, batch: &[f32], d: usize) -> Result<f64> {
        let nb = batch.len() / d;
        let cb = self.codebook.as_ref().ok_or(Error::NotFitted)?;
        let codes = Encoder::new(cb, &self.cfg.lasso_config())?.encode(batch)?;
        let objectives = codes.objectives(cb, batch, self.cfg.lambda);
        let cost = objectives.iter().sum::<f64>() / nb as f64;
        // Candidates for replacing unused atoms, in order of use.
        let mut candidates: Vec<usize> = (0..nb).collect();
        match self.cfg.resample_rule {
            ResampleRule::Random => candidates.shuffle(&mut self.rng),
            ResampleRule::WorstCoded => {
                candidates.sort_by(|&a, &b| objectives[b].total_cmp(&objectives[a]).then(a.cmp(&b)))
            }
        }
        self.batch_costs.push(cost);

        // Forgetting factor β_t.
        let beta = match self.cfg.forgetting_factor {
            Some(b) => b,
            None => spams_forgetting_factor(self.step, self.cfg.batch_size),
        };
        self.s *= beta;
        if self.s < 1e-20 {
            let s = self.s as f32;
            self.a.iter_mut().for_each(|v| *v *= s);
            self.b.iter_mut().for_each(|v| *v *= s);
            self.s = 1.0;
        }
        let inc = (1.0 / (nb as f64 * self.s)) as f32;
        self.accumulate(&codes, batch, d, inc);
        self.step += 1;
        // Early on most atoms are unused only because few descriptors were seen: resampling
        // them then would replace the data-drawn initial atoms by copies of a few early
        // descriptors.
        let resample_ok = self.n_seen >= self.cfg.resample_warmup;
        self.n_seen += nb;
        for sweep in 0..self.cfg.sweeps {
            // Later sweeps leave resampled atoms alone: a second draw would discard the first.
            self.update_atoms(batch, d, &candidates, resample_ok && sweep == 0);
        }
        Ok(cost)
    }

    /// Adds `inc · Σ w wᵀ` to `A / s` and `inc · Σ x wᵀ` to `B / s` over the batch's codes.
    fn accumulate(&mut self, codes: &Codes, batch: &[f32], d: usize, inc: f32) {
        let k = self.cfg.n_atoms;
        for i in 0..codes.n {
            let (idx, val) = codes.row(i);
            let x = &batch[i * d..(i + 1) * d];
            for (&p, &vp) in idx.iter().zip(val) {
                let p = p as usize;
                let vp = vp * inc;
                let arow = &mut self.a[p * k..(p + 1) * k];
                for (&q, &vq) in idx.iter().zip(val) {
                    arow[q as usize] += vp * vq;
                }
                for (bt, &xt) in self.b[p * d..(p + 1) * d].iter_mut().zip(x) {
                    *bt += vp * xt;
                }
            }
        }
    }

    /// One block-coordinate sweep over the atoms (Mairal 2010, Algorithm 2).
    ///
    /// Blocked for speed without changing the mathematics: for a block of [`SWEEP_BLOCK`] atoms,
    /// `D a_j` of all of them is one GEMM `A_block · D` against the current atoms; within the
    /// block each product is corrected by `Σ A_ji (d_i − d_i^old)` for the block's atoms
    /// already updated, which gives exactly the Gauss–Seidel order of the unblocked sweep.
    fn update_atoms(&mut self, batch: &[f32], d: usize, candidates: &[usize], resample: bool) {
        let cb = self.codebook.as_mut().expect("initialised");
        let k = cb.k;
        let nb = batch.len() / d;
        let mut e = vec![0.0f32; SWEEP_BLOCK * d];
        let mut delta = vec![0.0f32; SWEEP_BLOCK * d];
        let mut u = vec![0.0f64; d];
        let mut next_candidate = 0;
        for s0 in (0..k).step_by(SWEEP_BLOCK) {
            let bs = SWEEP_BLOCK.min(k - s0);
            matmul(
                MatMut::from_row_major_slice_mut(&mut e[..bs * d], bs, d),
                Accum::Replace,
                MatRef::from_row_major_slice(&self.a[s0 * k..(s0 + bs) * k], bs, k),
                MatRef::from_row_major_slice(&cb.atoms, k, d),
                1.0f32,
                Par::Seq,
            );
            for jj in 0..bs {
                let j = s0 + jj;
                let old: Vec<f32> = cb.atoms[j * d..(j + 1) * d].to_vec();
                let ajj = self.a[j * k + j] as f64;
                let mut replace = false;
                if ajj * self.s < self.cfg.resample_threshold || ajj <= 0.0 {
                    if !resample {
                        delta[jj * d..(jj + 1) * d].fill(0.0);
                        continue;
                    }
                    replace = true;
                } else {
                    let da = &mut e[jj * d..(jj + 1) * d];
                    for ii in 0..jj {
                        let a = self.a[j * k + s0 + ii];
                        if a != 0.0 {
                            for (o, &dl) in da.iter_mut().zip(&delta[ii * d..(ii + 1) * d]) {
                                *o += a * dl;
                            }
                        }
                    }
                    let bj = &self.b[j * d..(j + 1) * d];
                    for t in 0..d {
                        u[t] = old[t] as f64 + (bj[t] as f64 - da[t] as f64) / ajj;
                    }
                    let norm = u.iter().map(|v| v * v).sum::<f64>().sqrt();
                    if norm > 1e-10 {
                        set_unit(&mut cb.atoms[j * d..(j + 1) * d], &u);
                    } else {
                        replace = true;
                    }
                }
                if replace {
                    let i = candidates[next_candidate % nb];
                    next_candidate += 1;
                    let row = noisy_copy(&batch[i * d..(i + 1) * d], &mut self.rng);
                    set_unit(
                        &mut cb.atoms[j * d..(j + 1) * d],
                        &row.iter().map(|&v| v as f64).collect::<Vec<_>>(),
                    );
                    self.n_resampled += 1;
                }
                for t in 0..d {
                    delta[jj * d + t] = cb.atoms[j * d + t] - old[t];
                }
            }
        }
    }
}

/// The default forgetting factor β_t applied to `A`, `B` before mini-batch `step` (0-based) of
/// `batch_size` descriptors is added: SPAMS `trainDL`'s schedule (Mairal et al. 2010 §3.4.3
/// with ρ = 1), `β_t = (θ + 1 − b)/(θ + 1)` with `θ = t·b` while `t < b` and `b² + t − b` after.
/// For `t < b` this is ≈ `(t − 1)/t`, so batch s keeps a weight ∝ s: the first batch, coded
/// against the raw initial codebook, is all but dropped at step 1 (β = 1/(b + 1)), and the
/// window then grows to ≈ b batches. (scikit-learn evaluates the same formula at t + 1, which
/// keeps the first batch at half weight; on our real dense SIFT that was slightly worse, by
/// about the spread between shuffling seeds; see BENCHMARKS.md.)
/// Step 0 has no statistics to forget, so β_0 = 1.
pub fn spams_forgetting_factor(step: usize, batch_size: usize) -> f64 {
    if step == 0 {
        return 1.0;
    }
    let (t, b) = (step as f64, batch_size as f64);
    let theta = if step < batch_size {
        t * b
    } else {
        b * b + t - b
    };
    (theta + 1.0 - b) / (theta + 1.0)
}

/// Atoms per GEMM block of the dictionary sweep.
const SWEEP_BLOCK: usize = 64;

fn set_unit(dst: &mut [f32], u: &[f64]) {
    let norm = u.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
    for (o, &v) in dst.iter_mut().zip(u) {
        *o = (v / norm) as f32;
    }
}

/// A copy of `row` with Gaussian noise of 1 % of its standard deviation (scikit-learn's
/// resampling rule), so that a resampled atom never duplicates a descriptor exactly.
fn noisy_copy(row: &[f32], rng: &mut ChaCha8Rng) -> Vec<f32> {
    let n = row.len() as f64;
    let mean = row.iter().map(|&v| v as f64).sum::<f64>() / n;
    let var = row.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
    let std = if var > 0.0 { var.sqrt() } else { 1.0 };
    let normal = Normal::new(0.0, 0.01 * std).expect("positive std");
    row.iter().map(|&v| v + normal.sample(rng) as f32).collect()
}

impl matrix::estimator::Estimator for DictionaryLearner {
    type Error = Error;
}

impl matrix::estimator::Unsupervised for DictionaryLearner {
    fn fit(&mut self, x: MatrixView<'_>) -> Result<()> {
        DictionaryLearner::fit(self, x).map(|_| ())
    }
}

impl matrix::estimator::Transform for DictionaryLearner {
    type Output = Codes;
    fn transform(&self, x: MatrixView<'_>) -> Result<Codes> {
        DictionaryLearner::transform(self, x)
    }
}
