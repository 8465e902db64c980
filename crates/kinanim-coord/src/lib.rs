//! Coordination of release variables across throws: how a thrower's release speed, angle and
//! height are combined so that their errors cancel at the target.
//!
//! Kudo's ICRV (Index of Coordination for Release Variables) measures that compensation. Its
//! published formula could not be found, so this crate implements the covariation-by-
//! randomization index the ICRV belongs to (the randomization method of Müller & Sternad 2003,
//! *Biol. Cybern.* 89:22–33): the miss variance that the same release values would give if they
//! were combined at random, over the miss variance of the throws as they were. Next to it are
//! the TNC costs and the UCM variance ratio, computed on the same execution space.
//!
//! # Definitions
//!
//! **Execution space.** x = (speed v m/s, angle θ rad, height h m) of each throw. The result
//! function miss(x) is the signed miss of the ballistic projectile released at (x_R, h) with
//! speed v at angle θ at the target ([`kinanim_ball::outcome`] with the [`Target`]; g = 9.81
//! m/s²). By default each trial keeps its own release x_R ([`HoldX::Own`]): trial i's
//! (recombined) execution is thrown from x_R,i ([`BallisticEach`], `miss_at(x, i)`), so the
//! analysed miss is the recorded miss; [`HoldX::Mean`] holds x_R at the block's mean
//! ([`Ballistic`]`{ release_x_m, target }`). With [`Variables::WithX`] the release x is a fourth
//! execution variable ([`BallisticWithX`] over (v, θ, h, x), a [`Model`]`<4>`): TNC and the UCM
//! work in four dimensions (T's coarse grid 21⁴, step 0.3 SD), while the ICRV and the optimal C
//! equal those with each throw's own x (a four-way shuffle relabelled to keep x in its trial is
//! a three-way one), so the ICRV is computed on [`BallisticEach`]. A throw that never
//! reaches the target's plane has a NaN miss. [`Linear`] (miss = w·x + offset) is the test
//! function with known answers.
//!
//! **ICRV of a block** ([`icrv`]). actual = population variance of miss(xᵢ) over the block's n
//! trials. Surrogate: permute each variable independently across the block's trials (K
//! permutations, default 1000; Fisher–Yates driven by xoshiro256++ seeded through SplitMix64, see
//! [`rng`]), and compute the population variance of the miss of each surrogate block.
//! - index = mean surrogate variance / actual variance (> 1: compensating covariation; ≈ 1: the
//!   variables are combined as if independent; < 1: their errors add up);
//! - p_value = (1 + #{surrogate variance ≤ actual variance}) / (K + 1): one-sided, small when
//!   the actual variance is unusually small for the release values' random recombinations;
//! - surrogate_ratio_quantiles = the 2.5 % and 97.5 % quantiles of (surrogate variance / actual
//!   variance) over the K surrogates (linear interpolation between order statistics, R's type
//!   7). Under the null of no covariation the actual block is one more draw from the surrogate
//!   distribution, so the ratio 1 lies inside this interval with probability ≈ 95 %; a lower
//!   quantile above 1 means compensation at the 2.5 % level.
//!
//! **TNC** ([`tnc`]; Müller & Sternad 2004, costs as in Cohen & Sternad 2009). Performance
//! P = mean |miss| over the block (metres).
//! - Tolerance cost T = P(actual) − min over rigid shifts of the cloud (add the same Δ to every
//!   trial's x) of P(shifted). The search: a coarse grid of 41³ shifts over ±3 SD of each
//!   variable around the data (step 0.15 SD, Δ = 0 included), plus one extra candidate, the
//!   linearised shift that puts the block mean on the solution manifold (the minimum-norm Δ in
//!   SD units, from the gradient at the mean); then, from the best of these, a pattern search
//!   on ever finer grids: the 3³ stencil of ± one step in each variable, moving to the best
//!   neighbour while one improves and halving the step when none does, down to 0.15·2⁻²⁰ SD
//!   (≈ 1.4·10⁻⁷ SD), at most 10 000 moves. A candidate replaces the best so far only when it
//!   lowers Σ|miss| by more than a relative 10⁻¹², so rounding cannot make the search drift
//!   along the manifold. Every candidate stays inside the box of ±`t_bound_sd` SDs of each
//!   variable ([`CoordOptions::t_bound_sd`], default 3: Cohen & Sternad search a fixed, bounded
//!   execution space; an unbounded walk once reached +8 SD of speed); the shift used is
//!   reported. A shift whose throws do not all reach the target's plane is not a candidate.
//! - Noise cost N = P(actual) − min over shrink factors s ∈ [0, 1] (xᵢ → mean + s·(xᵢ − mean)) of
//!   P(shrunk). The search: s on a grid of 101 values (step 0.01), then 101 values on
//!   [s* − 0.01, s* + 0.01] ∩ [0, 1] around the best s* (step ≤ 0.0002), with the same
//!   acceptance rule.
//! - Covariation cost C = P(actual) − P(after pairwise swaps): repeatedly swap one variable's
//!   values between two trials when it lowers the sum of |miss| (by more than a relative 10⁻¹²),
//!   until no swap does; at most 1000 sweeps. Re-pairing the values is a 3-D assignment problem
//!   (NP-hard) and the swaps find a local optimum that depends on their order, so they run
//!   [`CoordOptions::c_restarts`] times (default 20): first in the fixed order (variable v, θ,
//!   h; trial i; trial j > i), then in seeded random orders of the variables and the trials.
//!   C is the best, and the spread over the runs is reported. Blocks of at most
//!   [`EXHAUSTIVE_C_MAX_TRIALS`] (6) trials get the exhaustive optimum over all (n!)² re-pairings.
//! - All costs ≥ 0: each search starts from the actual cloud (Δ = 0, s = 1, no swap) and keeps
//!   only improvements, so a cost could come out negative by rounding alone; any such tiny
//!   negative is clamped to 0.
//!
//! **UCM** ([`ucm`]; Scholz & Schöner 1999) at the block mean. J = ∂miss/∂x by central
//! differences with step 10⁻⁴ SD of each variable. With `standardize` (the default of
//! [`CoordOptions`]) each variable is divided by its (population) SD across the block and J is
//! scaled accordingly (J_j · SD_j); otherwise raw units. Deviations dᵢ = xᵢ − mean. The UCM is the
//! null space of J (2-D here), ORT its 1-D complement (along J).
//! V_UCM = Σ|proj_UCM dᵢ|² / (n·dim_UCM), V_ORT = Σ|proj_ORT dᵢ|² / (n·dim_ORT) (per degree of
//! freedom, population), ΔV = (V_UCM − V_ORT) / V_TOT with V_TOT = Σ|dᵢ|² / (n·3); the
//! [`Ucm::normalisation`] field says "per-dof, ΔV = (V_UCM − V_ORT)/V_TOT". ΔV lies in [−3, 1.5];
//! > 0 means more variance along the manifold than across it. Standardized, V_TOT = 1.
//!
//! **Blocks** ([`blocks`], [`analyze_blocks`]). Consecutive blocks of `per_block` trials
//! (default 30); the last block holds what is left and may be shorter. Each block's model is
//! [`BlockModel::new`] (own release x per trial, or the block's mean); block k (0-based) draws its
//! permutations from the seed that is the (k + 1)-th output of `SplitMix64::new(options.seed)`.
//!
//! Errors ([`CoordError`]): a block with fewer than 3 trials, a release variable (or, for the
//! ICRV, the miss) with zero variance across the block, non-finite values (a release variable,
//! a miss at the actual data, a surrogate's miss), a zero or non-finite gradient (UCM).

use std::ops::Range;

use kinanim_ball::{outcome, ReleaseState, Target, G_M_PER_S2};

mod icrv;
pub mod rng;
mod tnc;
mod ucm;

pub use icrv::{exact_expected_surrogate_variance, icrv, Icrv, EXACT_P_MAX_TRIALS, EXACT_P_PER_SLOT_MAX_TRIALS};
pub use tnc::{tnc, tnc_with, Tnc, TncOptions, EXHAUSTIVE_C_MAX_TRIALS, EXHAUSTIVE_C_PER_SLOT_MAX_TRIALS};
pub use ucm::{delta_v_z, delta_v_z_in, ucm, Ucm, UCM_NORMALISATION};

/// Names of the execution variables, in order (with [`Variables::WithX`], "release x" fourth).
pub const VARIABLES: [&str; 3] = ["release speed", "release angle", "release height"];

fn variable_name(j: usize) -> &'static str {
    VARIABLES.get(j).copied().unwrap_or("release x")
}

/// Which release variables are the execution space's (permuted, shifted, shrunk, re-paired).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Variables {
    /// Speed, angle and height (the paper's); the release x enters as [`HoldX`] says.
    #[default]
    SpeedAngleHeight,
    /// Speed, angle, height and the release x, a fourth variable ([`BallisticWithX`]).
    WithX,
}

impl std::str::FromStr for Variables {
    type Err = String;
    /// `speed,angle,height` or `speed,angle,height,x` (spaces and case ignored).
    fn from_str(s: &str) -> Result<Variables, String> {
        let names: Vec<String> = s.split(',').map(|v| v.trim().to_ascii_lowercase()).collect();
        match names.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
            ["speed", "angle", "height"] => Ok(Variables::SpeedAngleHeight),
            ["speed", "angle", "height", "x"] => Ok(Variables::WithX),
            _ => Err(format!("{s:?}: expected speed,angle,height or speed,angle,height,x")),
        }
    }
}

impl Variables {
    pub fn names(self) -> &'static [&'static str] {
        match self {
            Variables::SpeedAngleHeight => &["speed", "angle", "height"],
            Variables::WithX => &["speed", "angle", "height", "x"],
        }
    }
}

/// A result function over D execution variables, as TNC and UCM see it; every
/// [`ResultFunction`] is one with D = 3.
/// (Its methods are named apart from [`ResultFunction`]'s so both can be in scope.)
pub trait Model<const D: usize> {
    /// The miss in the block's mean context ([`ResultFunction::miss`]).
    fn result(&self, x: [f64; D]) -> f64;
    /// The miss in trial `slot`'s context ([`ResultFunction::miss_at`]).
    fn result_at(&self, x: [f64; D], slot: usize) -> f64;
    fn depends_on_slot(&self) -> bool;
}

impl<F: ResultFunction + ?Sized> Model<3> for F {
    #[inline]
    fn result(&self, x: [f64; 3]) -> f64 {
        self.miss(x)
    }
    #[inline]
    fn result_at(&self, x: [f64; 3], slot: usize) -> f64 {
        self.miss_at(x, slot)
    }
    fn depends_on_slot(&self) -> bool {
        self.per_slot()
    }
}

/// The ballistic miss over (speed, angle, height, release x): x is an execution variable like
/// the others ([`Variables::WithX`]), so a shift or shrink moves it and C re-pairs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallisticWithX {
    pub target: Target,
}

impl Model<4> for BallisticWithX {
    #[inline]
    fn result(&self, [v, theta, h, x]: [f64; 4]) -> f64 {
        Ballistic { release_x_m: x, target: self.target }.miss([v, theta, h])
    }
    #[inline]
    fn result_at(&self, x: [f64; 4], _slot: usize) -> f64 {
        self.result(x)
    }
    fn depends_on_slot(&self) -> bool {
        false
    }
}

/// One throw's release and result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Throw {
    pub speed_m_per_s: f64,
    pub angle_rad: f64,
    pub height_m: f64,
    /// Release x (toward the target), metres.
    pub x_m: f64,
    /// Signed miss as recorded (measured or true), metres.
    pub miss_m: f64,
}

impl Throw {
    /// The throw's point in execution space: (speed, angle, height).
    pub fn execution(&self) -> [f64; 3] {
        [self.speed_m_per_s, self.angle_rad, self.height_m]
    }
    /// (speed, angle, height, release x), for [`Variables::WithX`].
    pub fn execution_with_x(&self) -> [f64; 4] {
        [self.speed_m_per_s, self.angle_rad, self.height_m, self.x_m]
    }
}

/// Consecutive blocks of `per_block` trials over `0..n_trials`; the last block holds what is
/// left and may be shorter. Empty when `per_block` is 0 or there are no trials.
pub fn blocks(n_trials: usize, per_block: usize) -> Vec<Range<usize>> {
    if per_block == 0 {
        return Vec::new();
    }
    (0..n_trials).step_by(per_block).map(|start| start..(start + per_block).min(n_trials)).collect()
}

/// The result of an execution: the signed miss, metres (NaN when undefined).
///
/// A result function may also depend on which trial (slot) of the block the execution is
/// evaluated for — each throw's own release x: [`ResultFunction::miss_at`]. The analyses
/// evaluate trial i's (recombined) execution with `miss_at(x, i)`; the UCM's Jacobian and the
/// tolerance cost's linearised candidate use `miss` (the block's mean context).
pub trait ResultFunction {
    fn miss(&self, x: [f64; 3]) -> f64;
    /// The miss of `x` executed in trial `slot`'s context; by default no context.
    #[inline]
    fn miss_at(&self, x: [f64; 3], _slot: usize) -> f64 {
        self.miss(x)
    }
    /// Whether [`ResultFunction::miss_at`] depends on the slot.
    fn per_slot(&self) -> bool {
        false
    }
    /// Where the slot dependence is a known basis: `miss_at(x, i) = Σₖ slot_weights(i)[k] ·
    /// slot_basis(x)[k]` wherever the miss is defined (`None`: no such form, or `x` outside
    /// where it holds). Lets the exact ICRV stay an n³ computation.
    fn slot_basis(&self, _x: [f64; 3]) -> Option<[f64; 3]> {
        None
    }
    fn slot_weights(&self, _slot: usize) -> Option<[f64; 3]> {
        None
    }
    /// The slot basis in factors, where its grids factor as [`icrv::FactoredBasis`] says: the
    /// exact ICRV then takes n² steps, not n³. By default none.
    fn slot_basis_factored(&self, _xs: &[[f64; 3]]) -> Option<icrv::FactoredBasis> {
        None
    }
    /// The slot basis over every combination of the block's values, grid k at
    /// `(a·n + b)·n + c` for (v_a, θ_b, h_c); `None` where a basis is undefined or not finite.
    /// By default cell by cell from [`ResultFunction::slot_basis`].
    fn slot_basis_grids(&self, xs: &[[f64; 3]]) -> Option<[Vec<f64>; 3]> {
        let n = xs.len();
        let mut grids = [vec![0.0; n * n * n], vec![0.0; n * n * n], vec![0.0; n * n * n]];
        for a in 0..n {
            for b in 0..n {
                for c in 0..n {
                    let g = self.slot_basis([xs[a][0], xs[b][1], xs[c][2]])?;
                    for (grid, v) in grids.iter_mut().zip(g) {
                        if !v.is_finite() {
                            return None;
                        }
                        grid[(a * n + b) * n + c] = v;
                    }
                }
            }
        }
        Some(grids)
    }
}

impl<F: ResultFunction + ?Sized> ResultFunction for &F {
    #[inline]
    fn miss(&self, x: [f64; 3]) -> f64 {
        (**self).miss(x)
    }
    #[inline]
    fn miss_at(&self, x: [f64; 3], slot: usize) -> f64 {
        (**self).miss_at(x, slot)
    }
    fn per_slot(&self) -> bool {
        (**self).per_slot()
    }
    fn slot_basis(&self, x: [f64; 3]) -> Option<[f64; 3]> {
        (**self).slot_basis(x)
    }
    fn slot_weights(&self, slot: usize) -> Option<[f64; 3]> {
        (**self).slot_weights(slot)
    }
    fn slot_basis_grids(&self, xs: &[[f64; 3]]) -> Option<[Vec<f64>; 3]> {
        (**self).slot_basis_grids(xs)
    }
    fn slot_basis_factored(&self, xs: &[[f64; 3]]) -> Option<icrv::FactoredBasis> {
        (**self).slot_basis_factored(xs)
    }
}

/// How the release x enters a block's result function.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum HoldX {
    /// Each throw keeps its own release x (the default): the analysed miss is the recorded miss,
    /// and a recombined execution is thrown from the release x of the trial it stands in.
    #[default]
    Own,
    /// The release x is held at the block's mean for every throw (kinanim ≤ 0.1's behaviour).
    Mean,
}

impl std::str::FromStr for HoldX {
    type Err = String;
    /// `own` or `mean`.
    fn from_str(s: &str) -> Result<HoldX, String> {
        match s {
            "own" => Ok(HoldX::Own),
            "mean" => Ok(HoldX::Mean),
            _ => Err(format!("{s:?}: expected own or mean")),
        }
    }
}

impl HoldX {
    pub fn name(self) -> &'static str {
        match self {
            HoldX::Own => "own",
            HoldX::Mean => "mean",
        }
    }
}

/// The ballistic projectile of [`Ballistic`] thrown from each trial's own release x
/// (`release_x_m[slot]`); `miss` (no slot) throws from their mean.
#[derive(Clone, Debug, PartialEq)]
pub struct BallisticEach {
    pub release_x_m: Vec<f64>,
    pub mean_release_x_m: f64,
    pub target: Target,
}

impl BallisticEach {
    pub fn new(release_x_m: Vec<f64>, target: Target) -> Self {
        let mean_release_x_m = release_x_m.iter().sum::<f64>() / release_x_m.len().max(1) as f64;
        BallisticEach { release_x_m, mean_release_x_m, target }
    }
}

impl ResultFunction for BallisticEach {
    #[inline]
    fn miss(&self, x: [f64; 3]) -> f64 {
        Ballistic { release_x_m: self.mean_release_x_m, target: self.target }.miss(x)
    }
    #[inline]
    fn miss_at(&self, x: [f64; 3], slot: usize) -> f64 {
        let release_x_m = self.release_x_m.get(slot).copied().unwrap_or(self.mean_release_x_m);
        Ballistic { release_x_m, target: self.target }.miss(x)
    }
    fn per_slot(&self) -> bool {
        true
    }
    /// At a vertical target plane x = X, with d = X − x the throw's distance: miss = (h − Y) +
    /// d·tan θ − d²·g/(2v²cos²θ), defined for v·cos θ > 0 and d > 0.
    fn slot_basis(&self, [v, theta, h]: [f64; 3]) -> Option<[f64; 3]> {
        if self.target.plane != kinanim_ball::TargetPlane::Vertical || !(v * theta.cos() > 0.0) {
            return None;
        }
        let c = theta.cos();
        Some([h - self.target.y_m, theta.tan(), -G_M_PER_S2 / (2.0 * v * v * c * c)])
    }
    fn slot_weights(&self, slot: usize) -> Option<[f64; 3]> {
        let d = self.target.x_m - *self.release_x_m.get(slot)?;
        (d > 0.0 && self.target.plane == kinanim_ball::TargetPlane::Vertical).then_some([1.0, d, d * d])
    }
    /// h − Y depends on c only, tan θ on b, −g/(2v²cos²θ) on a and b.
    fn slot_basis_factored(&self, xs: &[[f64; 3]]) -> Option<icrv::FactoredBasis> {
        if self.target.plane != kinanim_ball::TargetPlane::Vertical {
            return None;
        }
        let n = xs.len();
        let cos: Vec<f64> = xs.iter().map(|x| x[1].cos()).collect();
        let tan: Vec<f64> = xs.iter().map(|x| x[1].tan()).collect();
        let mut quad = vec![0.0; n * n];
        for a in 0..n {
            let v = xs[a][0];
            for b in 0..n {
                if !(v * cos[b] > 0.0) {
                    return None;
                }
                quad[a * n + b] = -G_M_PER_S2 / (2.0 * v * v * cos[b] * cos[b]);
            }
        }
        let lift: Vec<f64> = xs.iter().map(|x| x[2] - self.target.y_m).collect();
        if !(quad.iter().chain(&tan).chain(&lift).all(|v| v.is_finite())) {
            return None;
        }
        Some(icrv::FactoredBasis { c_only: lift, b_only: tan, ab: quad })
    }
    /// The factored basis ([`ResultFunction::slot_basis_factored`]) spread over the grids.
    fn slot_basis_grids(&self, xs: &[[f64; 3]]) -> Option<[Vec<f64>; 3]> {
        let f = self.slot_basis_factored(xs)?;
        let n = xs.len();
        let mut grids = [vec![0.0; n * n * n], vec![0.0; n * n * n], vec![0.0; n * n * n]];
        for a in 0..n {
            for b in 0..n {
                let row = (a * n + b) * n;
                grids[0][row..row + n].copy_from_slice(&f.c_only);
                grids[1][row..row + n].fill(f.b_only[b]);
                grids[2][row..row + n].fill(f.ab[a * n + b]);
            }
        }
        Some(grids)
    }
}

/// A block's result function as [`CoordOptions::hold_x`] asks.
#[derive(Clone, Debug, PartialEq)]
pub enum BlockModel {
    Mean(Ballistic),
    Own(BallisticEach),
}

impl BlockModel {
    /// The block's three-variable model. With [`Variables::WithX`] this is each throw's own x:
    /// the ICRV and C of four independently permuted variables equal those of three permuted
    /// against each trial's own x (relabel every recombination so x stays in its trial), so the
    /// ICRV is computed on it.
    pub fn new(throws: &[Throw], options: &CoordOptions) -> Self {
        let xs: Vec<f64> = throws.iter().map(|t| t.x_m).collect();
        let hold_x = if options.variables == Variables::WithX { HoldX::Own } else { options.hold_x };
        match hold_x {
            HoldX::Own => BlockModel::Own(BallisticEach::new(xs, options.target)),
            HoldX::Mean => BlockModel::Mean(Ballistic {
                release_x_m: xs.iter().sum::<f64>() / xs.len().max(1) as f64,
                target: options.target,
            }),
        }
    }
}

impl ResultFunction for BlockModel {
    #[inline]
    fn miss(&self, x: [f64; 3]) -> f64 {
        match self {
            BlockModel::Mean(f) => f.miss(x),
            BlockModel::Own(f) => f.miss(x),
        }
    }
    #[inline]
    fn miss_at(&self, x: [f64; 3], slot: usize) -> f64 {
        match self {
            BlockModel::Mean(f) => f.miss(x),
            BlockModel::Own(f) => f.miss_at(x, slot),
        }
    }
    fn per_slot(&self) -> bool {
        matches!(self, BlockModel::Own(_))
    }
    fn slot_basis(&self, x: [f64; 3]) -> Option<[f64; 3]> {
        match self {
            BlockModel::Mean(_) => None,
            BlockModel::Own(f) => f.slot_basis(x),
        }
    }
    fn slot_weights(&self, slot: usize) -> Option<[f64; 3]> {
        match self {
            BlockModel::Mean(_) => None,
            BlockModel::Own(f) => f.slot_weights(slot),
        }
    }
    fn slot_basis_grids(&self, xs: &[[f64; 3]]) -> Option<[Vec<f64>; 3]> {
        match self {
            BlockModel::Mean(_) => None,
            BlockModel::Own(f) => f.slot_basis_grids(xs),
        }
    }
    fn slot_basis_factored(&self, xs: &[[f64; 3]]) -> Option<icrv::FactoredBasis> {
        match self {
            BlockModel::Mean(_) => None,
            BlockModel::Own(f) => f.slot_basis_factored(xs),
        }
    }
}

/// The ballistic projectile from (release_x_m, h) with speed v at angle θ, g = 9.81 m/s²: the
/// signed miss at the target ([`kinanim_ball::outcome`]); NaN when it never reaches the
/// target's plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ballistic {
    pub release_x_m: f64,
    pub target: Target,
}

impl ResultFunction for Ballistic {
    #[inline]
    fn miss(&self, [v, theta, h]: [f64; 3]) -> f64 {
        let release = ReleaseState::from_polar([self.release_x_m, h], v, theta);
        outcome(&release, &self.target, G_M_PER_S2).map_or(f64::NAN, |o| o.miss_m)
    }
}

/// A linear result function, miss = weights · x + offset: the test case with known answers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linear {
    pub weights: [f64; 3],
    pub offset: f64,
}

impl ResultFunction for Linear {
    #[inline]
    fn miss(&self, x: [f64; 3]) -> f64 {
        self.weights[0] * x[0] + self.weights[1] * x[1] + self.weights[2] * x[2] + self.offset
    }
}

/// Why a block cannot be analysed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CoordError {
    #[error("a block needs at least 3 trials, this one has {trials}")]
    TooFewTrials { trials: usize },
    /// `trial` counts from 0 within the slice given.
    #[error("trial {trial}: the {what} is not finite")]
    NonFinite { trial: usize, what: &'static str },
    #[error("degenerate: the {what} is the same in every throw of the block (nothing to recombine)")]
    ZeroVariance { what: &'static str },
    #[error("a surrogate (permuted) block has a throw whose miss is not finite")]
    NonFiniteSurrogate,
    #[error("the result function's gradient at the block mean is zero or not finite: no UCM")]
    BadGradient,
    #[error("the ICRV needs at least one permutation")]
    NoPermutations,
    #[error("the block size must be at least 1")]
    ZeroBlockSize,
    #[error("too short: {trials} {} where a block has {per_block}", if *trials == 1 { "trial" } else { "trials" })]
    ShortBlock { trials: usize, per_block: usize },
    #[error("degenerate: {why}")]
    Degenerate { why: &'static str },
    /// Which block failed (1-based), its trials (0-based range) and why; the cause is part of
    /// the message, not a separate `source`, so error chains print it once.
    #[error("block {block} (trials {} to {}): {cause}", .trials.start + 1, .trials.end)]
    Block { block: usize, trials: Range<usize>, cause: Box<CoordError> },
}

/// Mean and population SD of each execution variable, after the checks every analysis needs.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cloud<const D: usize = 3> {
    pub mean: [f64; D],
    pub sd: [f64; D],
}

pub(crate) fn cloud<const D: usize>(xs: &[[f64; D]]) -> Result<Cloud<D>, CoordError> {
    if xs.len() < 3 {
        return Err(CoordError::TooFewTrials { trials: xs.len() });
    }
    for (trial, x) in xs.iter().enumerate() {
        if let Some(j) = (0..D).find(|&j| !x[j].is_finite()) {
            return Err(CoordError::NonFinite { trial, what: variable_name(j) });
        }
    }
    let n = xs.len() as f64;
    let mut mean = [0.0; D];
    for x in xs {
        for j in 0..D {
            mean[j] += x[j];
        }
    }
    mean = mean.map(|m| m / n);
    let mut var = [0.0; D];
    for x in xs {
        for j in 0..D {
            var[j] += (x[j] - mean[j]).powi(2);
        }
    }
    let sd = var.map(|v| (v / n).sqrt());
    // No spread beyond the rounding of the mean itself.
    let flat = |j: usize| !(sd[j] > 1e-12 * mean[j].abs());
    if (0..D).all(flat) {
        return Err(CoordError::Degenerate { why: "every throw of the block is the same" });
    }
    if let Some(j) = (0..D).find(|&j| flat(j) || !sd[j].is_finite()) {
        return Err(CoordError::ZeroVariance { what: variable_name(j) });
    }
    Ok(Cloud { mean, sd })
}

/// The misses of the actual throws, each checked finite.
pub(crate) fn actual_misses<const D: usize, F: Model<D> + ?Sized>(
    xs: &[[f64; D]],
    f: &F,
) -> Result<Vec<f64>, CoordError> {
    xs.iter()
        .enumerate()
        .map(|(trial, x)| {
            let m = f.result_at(*x, trial);
            if m.is_finite() {
                Ok(m)
            } else {
                Err(CoordError::NonFinite { trial, what: "miss" })
            }
        })
        .collect()
}

/// Every permutation of 0..n, and the orderings of the speeds to combine with them: all of
/// them where the miss depends on the trial (`per_slot`), else the identity alone (row order
/// aside, only the pairing of angle and height with speed matters). For the exhaustive
/// searches on small blocks.
pub(crate) fn orderings(n: usize, per_slot: bool) -> (Vec<Vec<usize>>, Vec<Vec<usize>>) {
    fn permutations(n: usize) -> Vec<Vec<usize>> {
        if n == 0 {
            return vec![Vec::new()];
        }
        let mut out = Vec::new();
        for p in permutations(n - 1) {
            for k in 0..=p.len() {
                let mut q = p.clone();
                q.insert(k, n - 1);
                out.push(q);
            }
        }
        out
    }
    let all = permutations(n);
    let speeds = if per_slot { all.clone() } else { vec![(0..n).collect()] };
    (all, speeds)
}

/// Relative step of the central differences, in SDs of each variable.
pub const GRADIENT_STEP_SD: f64 = 1e-4;

/// ∂miss/∂x at `at` by central differences with step `GRADIENT_STEP_SD · sd_j`, raw units;
/// `None` when not finite.
pub(crate) fn gradient<const D: usize, F: Model<D> + ?Sized>(f: &F, at: [f64; D], sd: [f64; D]) -> Option<[f64; D]> {
    let mut g = [0.0; D];
    for j in 0..D {
        let h = GRADIENT_STEP_SD * sd[j];
        let (mut up, mut down) = (at, at);
        up[j] += h;
        down[j] -= h;
        g[j] = (f.result(up) - f.result(down)) / (up[j] - down[j]);
    }
    g.iter().all(|v| v.is_finite()).then_some(g)
}

/// Settings of [`analyze_blocks`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoordOptions {
    pub per_block: usize,
    pub permutations: usize,
    pub seed: u64,
    pub target: Target,
    pub standardize: bool,
    /// The tolerance cost's search box, SDs of each variable.
    pub t_bound_sd: f64,
    /// Runs of the covariation cost's swaps (the first in fixed order, then seeded random).
    pub c_restarts: usize,
    /// Bootstrap resamples for the confidence intervals (0: none).
    pub bootstrap: usize,
    /// Bootstrap intervals for T, N and C too (each resample runs the three searches).
    pub ci_costs: bool,
    /// How the release x enters the result function (with [`Variables::WithX`] it is a
    /// variable, and this is not used).
    pub hold_x: HoldX,
    /// The execution variables.
    pub variables: Variables,
}

impl Default for CoordOptions {
    fn default() -> Self {
        CoordOptions {
            per_block: 30,
            permutations: 1000,
            seed: 1,
            target: Target::default(),
            standardize: true,
            t_bound_sd: 3.0,
            c_restarts: 20,
            bootstrap: 1000,
            ci_costs: false,
            hold_x: HoldX::Own,
            variables: Variables::SpeedAngleHeight,
        }
    }
}

/// One block's coordination.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockResult {
    /// 1-based.
    pub block: usize,
    pub trials: Range<usize>,
    /// The block's mean release x, metres (the result function's x with [`HoldX::Mean`]; with
    /// [`HoldX::Own`] each trial uses its own and the UCM's Jacobian this one).
    pub release_x_m: f64,
    /// Mean and sample SD (n − 1, the convention of every miss SD kinanim reports) of the
    /// recorded misses ([`Throw::miss_m`]), metres.
    pub miss_mean_m: f64,
    pub miss_sd_m: f64,
    pub icrv: Icrv,
    pub tnc: Tnc,
    pub ucm: Ucm,
    /// The UCM in the other units (raw when `ucm` is standardized and the reverse): both are
    /// reported, standardized ΔV being a function of the linear ICRV and not independent of it.
    pub ucm_other: Option<Ucm>,
    /// Seeded bootstrap 95 % intervals (percentile, B resamples of the block's trials) of the
    /// exact ICRV and of ΔV; `None` with B = 0 or where resamples degenerate.
    pub icrv_ci95: Option<[f64; 2]>,
    pub delta_v_ci95: Option<[f64; 2]>,
    /// With [`CoordOptions::ci_costs`], the same intervals of T, N and C (metres), in that order.
    pub costs_ci95: Option<[[f64; 2]; 3]>,
    /// Why the indices of this block mean little, where they do: a block whose actual misses
    /// all but vanish (perfect compensation) has an unbounded ICRV.
    pub degenerate: Option<String>,
}

/// ICRV, TNC and UCM of each block of `options.per_block` consecutive throws (see the crate
/// docs). Fails on the first block that cannot be analysed, saying which.
pub fn analyze_blocks(throws: &[Throw], options: &CoordOptions) -> Result<Vec<BlockResult>, CoordError> {
    if options.per_block == 0 {
        return Err(CoordError::ZeroBlockSize);
    }
    let mut seeds = rng::SplitMix64::new(options.seed);
    blocks(throws.len(), options.per_block)
        .into_iter()
        .enumerate()
        .map(|(k, range)| {
            let seed = seeds.next_u64();
            analyze_block(&throws[range.clone()], options, seed).map_or_else(
                |e| Err(CoordError::Block { block: k + 1, trials: range.clone(), cause: Box::new(e) }),
                |r| Ok(BlockResult { block: k + 1, trials: range.clone(), ..r }),
            )
        })
        .collect()
}

/// Every block analysed on its own: its number (1-based), its trials, and its result or why it
/// could not be analysed. A block shorter than `per_block` (the leftover at the end) is
/// [`CoordError::ShortBlock`]; the others are analysed whatever becomes of their neighbours.
pub fn analyze_each_block(
    throws: &[Throw],
    options: &CoordOptions,
) -> Vec<(usize, Range<usize>, Result<BlockResult, CoordError>)> {
    if options.per_block == 0 {
        return Vec::new();
    }
    let mut seeds = rng::SplitMix64::new(options.seed);
    blocks(throws.len(), options.per_block)
        .into_iter()
        .enumerate()
        .map(|(k, range)| {
            // Every block draws its seed, analysed or not, so a block's numbers never depend
            // on whether another one failed.
            let seed = seeds.next_u64();
            let result = if range.len() < options.per_block {
                Err(CoordError::ShortBlock { trials: range.len(), per_block: options.per_block })
            } else {
                analyze_block(&throws[range.clone()], options, seed).map(|r| BlockResult {
                    block: k + 1,
                    trials: range.clone(),
                    ..r
                })
            };
            (k + 1, range, result)
        })
        .collect()
}

/// Percentile bootstrap 95 % intervals of the exact ICRV and of ΔV over `options.bootstrap`
/// resamples (with replacement) of the block's trials, from a stream seeded by the block's seed.
/// Resamples the indices cannot be computed for (all one throw, a constant variable) are
/// dropped; fewer than half usable gives `None`.
fn bootstrap_ci(throws: &[Throw], options: &CoordOptions, seed: u64) -> (Option<[f64; 2]>, Option<[f64; 2]>) {
    let b = options.bootstrap;
    if b == 0 {
        return (None, None);
    }
    let n = throws.len();
    let mut rng = rng::Rng::new(seed ^ 0xB007_5742_u64);
    // The resamples drawn a few hundred at a time in the stream's order, then computed on the
    // cores, each the same whichever thread takes it, and kept in the drawing's order.
    let one = |draw: &Vec<usize>| -> (Option<f64>, Option<f64>) {
        let sample: Vec<Throw> = draw.iter().filter_map(|&k| throws.get(k).cloned()).collect();
        let xs: Vec<[f64; 3]> = sample.iter().map(Throw::execution).collect();
        if cloud(&xs).is_err() {
            return (None, None);
        }
        // Each resampled throw brings its own release x.
        let f = BlockModel::new(&sample, options);
        let misses: Option<Vec<f64>> =
            xs.iter().enumerate().map(|(i, x)| Some(f.miss_at(*x, i)).filter(|m| m.is_finite())).collect();
        let mut icrv = None;
        if let (Some(m), Some(e)) = (misses, icrv::exact_expected_surrogate_variance(&xs, &f)) {
            let mean = m.iter().sum::<f64>() / n as f64;
            let actual = m.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
            if actual > 0.0 && (e / actual).is_finite() {
                icrv = Some(e / actual);
            }
        }
        (icrv, block_ucm(&sample, options, options.standardize).ok().map(|u| u.delta_v))
    };
    let mut results: Vec<(Option<f64>, Option<f64>)> = Vec::with_capacity(b);
    while results.len() < b {
        let draws: Vec<Vec<usize>> = (0..DRAWN_AT_ONCE.min(b - results.len()))
            .map(|_| (0..n).map(|_| rng.below(n as u64) as usize).collect())
            .collect();
        results.extend(parallel_map(&draws, one));
    }
    let icrvs: Vec<f64> = results.iter().filter_map(|r| r.0).collect();
    let dvs: Vec<f64> = results.iter().filter_map(|r| r.1).collect();
    (percentile_ci95(icrvs, b), percentile_ci95(dvs, b))
}

/// Resamples or splits drawn before they are computed on the cores: enough to share, few
/// enough that their memory does not grow with the count asked for.
const DRAWN_AT_ONCE: usize = 256;

/// `f` of every item, in order, over the thread budget's cores.
fn parallel_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    kinanim_core::threads::map_in_order(items, kinanim_core::threads::budget(), f)
}

/// The 2.5 % and 97.5 % quantiles of a bootstrap's usable values, or `None` when fewer than
/// half of the `resamples` gave one.
fn percentile_ci95(mut values: Vec<f64>, resamples: usize) -> Option<[f64; 2]> {
    if values.len() * 2 < resamples {
        return None;
    }
    values.sort_by(f64::total_cmp);
    Some([icrv::quantile_sorted(&values, 0.025), icrv::quantile_sorted(&values, 0.975)])
}

/// Percentile bootstrap 95 % intervals of T, N and C over `options.bootstrap` resamples of the
/// block's trials, each resample running the three searches with the block's settings (so this
/// costs B times the block's TNC). The resamples are drawn from their own seeded stream; those
/// the costs cannot be computed on are dropped, fewer than half usable gives `None`.
fn bootstrap_costs_ci(
    throws: &[Throw],
    options: &CoordOptions,
    tnc_options: &TncOptions,
    seed: u64,
) -> Option<[[f64; 2]; 3]> {
    let b = options.bootstrap;
    if b == 0 {
        return None;
    }
    let n = throws.len();
    let mut rng = rng::Rng::new(seed ^ 0x7C05_7C1_u64);
    let mut costs: [Vec<f64>; 3] = Default::default();
    let mut sample = throws.to_vec();
    for _ in 0..b {
        for s in sample.iter_mut() {
            *s = throws[rng.below(n as u64) as usize];
        }
        if let Ok(t) = block_tnc(&sample, options, tnc_options) {
            for (v, c) in costs.iter_mut().zip([t.t_cost_m, t.n_cost_m, t.c_cost_m]) {
                if c.is_finite() {
                    v.push(c);
                }
            }
        }
    }
    let [t, n, c] = costs.map(|v| percentile_ci95(v, b));
    Some([t?, n?, c?])
}

/// A test between two blocks.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// The blocks compared (1-based), first then second.
    pub blocks: [usize; 2],
    /// What is compared: `exact ICRV` or `ΔV`.
    pub statistic: &'static str,
    /// The second block's value minus the first's.
    pub difference: f64,
    /// Two-sided permutation p: the share of random splits of the two blocks' pooled trials
    /// (sizes kept) whose |difference| is at least the observed one, (1 + k)/(1 + K).
    pub p_value: f64,
    /// Holm's step-down adjustment over the comparisons made together.
    pub p_adjusted: f64,
}

fn block_statistics(throws: &[Throw], options: &CoordOptions) -> Option<(f64, f64)> {
    let xs: Vec<[f64; 3]> = throws.iter().map(Throw::execution).collect();
    let f = BlockModel::new(throws, options);
    cloud(&xs).ok()?;
    let m: Vec<f64> = xs.iter().enumerate().map(|(i, x)| f.miss_at(*x, i)).collect();
    if m.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mean = m.iter().sum::<f64>() / m.len() as f64;
    let actual = m.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / m.len() as f64;
    let e = icrv::exact_expected_surrogate_variance(&xs, &f)?;
    // ΔV in the execution space the block's table reports (four variables with x).
    let dv = block_ucm(throws, options, options.standardize).ok()?.delta_v;
    (actual > 0.0).then_some((e / actual, dv))
}

/// The exact ICRV and ΔV of block `b` against block `a` (by default the first and the last), by
/// a permutation test over `permutations` seeded random splits of their pooled trials, with
/// Holm's adjustment over the two statistics.
pub fn compare_blocks(
    a: (usize, &[Throw]),
    b: (usize, &[Throw]),
    options: &CoordOptions,
    permutations: usize,
) -> Option<Vec<Comparison>> {
    let (sa, sb) = (block_statistics(a.1, options)?, block_statistics(b.1, options)?);
    let observed = [sb.0 - sa.0, sb.1 - sa.1];
    let mut pooled: Vec<Throw> = a.1.iter().chain(b.1).copied().collect();
    let na = a.1.len();
    let mut rng = rng::Rng::new(options.seed ^ 0xC0DE_0B10C);
    // The splits drawn a few hundred at a time in the stream's order (each shuffle of the
    // last); then their statistics on the cores, each the same whichever thread computes it.
    let split = |p: &Vec<Throw>| -> Option<[f64; 2]> {
        let (x, y) = (block_statistics(p.get(..na)?, options)?, block_statistics(p.get(na..)?, options)?);
        Some([y.0 - x.0, y.1 - x.1])
    };
    let mut differences: Vec<Option<[f64; 2]>> = Vec::with_capacity(permutations);
    while differences.len() < permutations {
        let splits: Vec<Vec<Throw>> = (0..DRAWN_AT_ONCE.min(permutations - differences.len()))
            .map(|_| {
                rng.shuffle(&mut pooled);
                pooled.clone()
            })
            .collect();
        differences.extend(parallel_map(&splits, split));
    }
    let mut extreme = [0usize; 2];
    let mut done = 0usize;
    for d in differences.into_iter().flatten() {
        done += 1;
        for (k, d) in d.iter().enumerate() {
            if d.abs() >= observed[k].abs() * (1.0 - 1e-9) {
                extreme[k] += 1;
            }
        }
    }
    if done == 0 {
        return None;
    }
    let p = extreme.map(|e| (1 + e) as f64 / (1 + done) as f64);
    // Holm over two: the smaller p times 2, the larger times 1, kept monotone.
    let (lo, hi) = if p[0] <= p[1] { (0, 1) } else { (1, 0) };
    let mut adj = [0.0; 2];
    adj[lo] = (2.0 * p[lo]).min(1.0);
    adj[hi] = p[hi].max(adj[lo]).min(1.0);
    let names = ["exact ICRV", "ΔV"];
    Some(
        (0..2)
            .map(|k| Comparison {
                blocks: [a.0, b.0],
                statistic: names[k],
                difference: observed[k],
                p_value: p[k],
                p_adjusted: adj[k],
            })
            .collect(),
    )
}

/// T, N and C of a block in the execution space [`CoordOptions::variables`] names.
fn block_tnc(throws: &[Throw], options: &CoordOptions, tnc_options: &TncOptions) -> Result<Tnc, CoordError> {
    match options.variables {
        Variables::SpeedAngleHeight => {
            let xs: Vec<[f64; 3]> = throws.iter().map(Throw::execution).collect();
            tnc_with(&xs, &BlockModel::new(throws, options), tnc_options)
        }
        Variables::WithX => {
            let xs: Vec<[f64; 4]> = throws.iter().map(Throw::execution_with_x).collect();
            tnc_with(&xs, &BallisticWithX { target: options.target }, tnc_options)
        }
    }
}

/// The UCM of a block in that execution space (a 3-D UCM in four variables with x).
fn block_ucm(throws: &[Throw], options: &CoordOptions, standardize: bool) -> Result<Ucm, CoordError> {
    match options.variables {
        Variables::SpeedAngleHeight => {
            let xs: Vec<[f64; 3]> = throws.iter().map(Throw::execution).collect();
            ucm(&xs, &BlockModel::new(throws, options), standardize)
        }
        Variables::WithX => {
            let xs: Vec<[f64; 4]> = throws.iter().map(Throw::execution_with_x).collect();
            ucm(&xs, &BallisticWithX { target: options.target }, standardize)
        }
    }
}

/// Blocks under this many trials get a warning: their indices rest on too few throws.
pub const MIN_RELIABLE_BLOCK: usize = 10;

fn analyze_block(throws: &[Throw], options: &CoordOptions, seed: u64) -> Result<BlockResult, CoordError> {
    if throws.len() < 3 {
        return Err(CoordError::TooFewTrials { trials: throws.len() });
    }
    for (trial, t) in throws.iter().enumerate() {
        if !t.x_m.is_finite() {
            return Err(CoordError::NonFinite { trial, what: "release x" });
        }
        if !t.miss_m.is_finite() {
            return Err(CoordError::NonFinite { trial, what: "recorded miss" });
        }
    }
    let n = throws.len() as f64;
    let release_x_m = throws.iter().map(|t| t.x_m).sum::<f64>() / n;
    let miss_mean_m = throws.iter().map(|t| t.miss_m).sum::<f64>() / n;
    let miss_sd_m = (throws.iter().map(|t| (t.miss_m - miss_mean_m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let xs: Vec<[f64; 3]> = throws.iter().map(Throw::execution).collect();
    let f = BlockModel::new(throws, options);
    let icrv = icrv(&xs, &f, options.permutations, seed)?;
    // The actual variance next to nothing against the surrogates': the index is a ratio to ~0.
    let degenerate = (icrv.actual_variance_m2 <= 1e-9 * icrv.mean_surrogate_variance_m2).then(|| {
        format!(
            "the throws compensate perfectly (actual miss variance {:.1e} m² against {:.1e} m² recombined): the ICRV \
             is unbounded and says only that",
            icrv.actual_variance_m2, icrv.mean_surrogate_variance_m2
        )
    });
    let tnc_options = TncOptions { t_bound_sd: options.t_bound_sd, c_restarts: options.c_restarts, seed };
    let (icrv_ci95, delta_v_ci95) = bootstrap_ci(throws, options, seed);
    let costs_ci95 = if options.ci_costs { bootstrap_costs_ci(throws, options, &tnc_options, seed) } else { None };
    Ok(BlockResult {
        costs_ci95,
        ucm_other: block_ucm(throws, options, !options.standardize).ok(),
        icrv_ci95,
        delta_v_ci95,
        degenerate,
        block: 0,
        trials: 0..throws.len(),
        release_x_m,
        miss_mean_m,
        miss_sd_m,
        icrv,
        tnc: block_tnc(throws, options, &tnc_options)?,
        ucm: block_ucm(throws, options, options.standardize)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_cover_the_trials_last_one_shorter() {
        assert_eq!(blocks(150, 30), vec![0..30, 30..60, 60..90, 90..120, 120..150]);
        assert_eq!(blocks(65, 30), vec![0..30, 30..60, 60..65]);
        assert_eq!(blocks(10, 30), vec![0..10]);
        assert!(blocks(0, 30).is_empty());
        assert!(blocks(10, 0).is_empty());
    }

    /// The factored basis's closed forms give what the n³ grids give (which the icrv module's
    /// tests check against enumerating the surrogates).
    #[test]
    fn the_factored_exact_icrv_equals_the_grids() {
        /// `BallisticEach` without its factored basis: the n³ grids.
        struct Grids(BallisticEach);
        impl ResultFunction for Grids {
            fn miss(&self, x: [f64; 3]) -> f64 {
                self.0.miss(x)
            }
            fn miss_at(&self, x: [f64; 3], slot: usize) -> f64 {
                self.0.miss_at(x, slot)
            }
            fn per_slot(&self) -> bool {
                true
            }
            fn slot_basis(&self, x: [f64; 3]) -> Option<[f64; 3]> {
                self.0.slot_basis(x)
            }
            fn slot_weights(&self, slot: usize) -> Option<[f64; 3]> {
                self.0.slot_weights(slot)
            }
            fn slot_basis_grids(&self, xs: &[[f64; 3]]) -> Option<[Vec<f64>; 3]> {
                self.0.slot_basis_grids(xs)
            }
        }
        let mut rng = rng::Rng::new(17);
        for n in [2, 3, 7, 30] {
            let xs: Vec<[f64; 3]> = (0..n)
                .map(|_| [6.0 + 2.0 * rng.uniform(), 0.2 + 0.6 * rng.uniform(), 0.5 + 0.5 * rng.uniform()])
                .collect();
            let release_x: Vec<f64> = (0..n).map(|_| 0.2 + 0.3 * rng.uniform()).collect();
            let f = BallisticEach::new(release_x, Target::default());
            assert!(f.slot_basis_factored(&xs).is_some());
            let factored = icrv::exact_expected_surrogate_variance(&xs, &f).unwrap();
            let grids = icrv::exact_expected_surrogate_variance(&xs, &Grids(f.clone())).unwrap();
            // The same sums in other orders (n³ terms added, ~1e-16 each): 1e-11 relative.
            assert!((factored - grids).abs() <= 1e-11 * grids.abs(), "n {n}: {factored} against {grids}");
        }
    }

    #[test]
    fn ballistic_matches_the_closed_form() {
        let f = Ballistic { release_x_m: 0.4, target: Target::default() };
        let (v, a, h) = (8.0, 0.6f64, 0.7);
        let t = (5.0 - 0.4) / (v * a.cos());
        let y = h + v * a.sin() * t - 0.5 * 9.81 * t * t;
        assert!((f.miss([v, a, h]) - (y - 1.0)).abs() < 1e-12);
        // Thrown backwards: never reaches the wall.
        assert!(f.miss([8.0, 2.0, 0.7]).is_nan());
    }

    #[test]
    fn gradient_of_linear_is_exact() {
        let f = Linear { weights: [1.5, -2.0, 0.25], offset: 3.0 };
        let g = gradient(&f, [1.0, 2.0, 3.0], [0.1, 0.2, 0.3]).unwrap_or_default();
        for (a, b) in g.iter().zip(f.weights) {
            assert!((a - b).abs() < 1e-9, "{g:?}");
        }
    }

    #[test]
    fn cloud_checks() {
        assert_eq!(cloud(&[[1.0; 3]; 2]).err(), Some(CoordError::TooFewTrials { trials: 2 }));
        let mut xs = vec![[1.0, 2.0, 3.0], [2.0, 3.0, 4.0], [0.0, 1.0, 5.0]];
        assert!(cloud(&xs).is_ok());
        xs[1][2] = f64::NAN;
        assert_eq!(cloud(&xs).err(), Some(CoordError::NonFinite { trial: 1, what: "release height" }));
        xs[1][2] = 4.0;
        for x in &mut xs {
            x[1] = 7.0;
        }
        assert_eq!(cloud(&xs).err(), Some(CoordError::ZeroVariance { what: "release angle" }));
    }

    #[test]
    fn analyze_blocks_reports_the_failing_block() {
        let t = |k: usize| Throw {
            speed_m_per_s: 7.0 + 0.1 * (k % 5) as f64,
            angle_rad: 0.6 + 0.01 * (k % 3) as f64,
            height_m: 0.8 + 0.01 * (k % 7) as f64,
            x_m: 0.4,
            miss_m: 0.0,
        };
        let throws: Vec<Throw> = (0..32).map(t).collect();
        let options = CoordOptions { permutations: 50, ..CoordOptions::default() };
        match analyze_blocks(&throws, &options) {
            Err(e @ CoordError::Block { .. }) => {
                assert_eq!(e.to_string(), "block 2 (trials 31 to 32): a block needs at least 3 trials, this one has 2");
                let CoordError::Block { block, trials, cause } = e else { unreachable!() };
                assert_eq!((block, trials), (2, 30..32));
                assert_eq!(*cause, CoordError::TooFewTrials { trials: 2 });
            }
            other => panic!("{other:?}"),
        }
        let ok = analyze_blocks(&throws[..30], &options);
        assert!(matches!(ok.as_deref(), Ok([b]) if b.block == 1 && b.trials == (0..30)), "{ok:?}");
        assert_eq!(
            analyze_blocks(&throws, &CoordOptions { per_block: 0, ..options }).err(),
            Some(CoordError::ZeroBlockSize)
        );
    }
}
