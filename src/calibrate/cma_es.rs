//! CMA-ES (docs/model.md section 7; Hansen's tutorial 2016, `cmaes.m` and `purecma`), with IPOP restarts
//! (Auger & Hansen 2005): a (mu/mu_w, lambda) evolution strategy with cumulative step-size
//! adaptation, rank-one and rank-mu covariance updates and a lazy eigendecomposition; on any
//! termination criterion the search restarts with a population multiplied by
//! `population_increase` (2: IPOP), sharing the run's evaluation budget.
//!
//! The objective is maximised; internally CMA-ES minimises `f = -objective` and ranks an invalid
//! (NaN) evaluation last. CMA-ES is unbounded by default; with `reflect_into_domain` it searches
//! the whole space and evaluates the mirror image of each sample in the domain
//! ([`Bounds::reflect`]), a genotype-phenotype map in the spirit of pycma's `BoundTransform`.

use super::archive::CvtArchive;
use super::emitter::{Emitter, Member};
use super::exact;
use super::linalg::{scale_and_rotate, symmetric_eigen, update_covariance};
use super::problem::{Bounds, Evaluation};
use crate::numeric::median;
use crate::seed::Rng;
use crate::validate::Valid;
use crate::Error;
use rand::Rng as _;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Where a (re)start places the mean.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// Always this point.
    Point(#[serde(with = "exact::floats")] Vec<f64>),
    /// A new uniform point of the domain at every (re)start (docs/model.md: x0 uniform in the domain).
    Uniform,
}

/// Settings of CMA-ES with restarts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CmaEsSettings {
    /// Initial population lambda; None: `4 + floor(3 ln n)` (paper: 120).
    pub population: Option<usize>,
    /// Initial step size sigma0 (paper: 0.5).
    #[serde(with = "exact::float")]
    pub sigma0: f64,
    /// Initial mean.
    pub start: Start,
    /// The genome domain: needed by [`Start::Uniform`] and `reflect_into_domain`.
    pub domain: Option<Bounds>,
    /// Evaluate samples reflected into the domain (see the module documentation).
    pub reflect_into_domain: bool,
    /// Population factor at each restart (2: IPOP; 1: restarts with the same population).
    #[serde(with = "exact::float")]
    pub population_increase: f64,
    /// Active CMA: negative weights for the worst samples in the rank-mu update (pycma's default
    /// `CMA_active`; Hansen's 2016 tutorial). False gives the original rank-mu update.
    pub active: bool,
    /// Most restarts (None: as many as the budget allows; 0: no restart).
    pub max_restarts: Option<u64>,
    /// TolFun: restart when the best f-values of the last `10 + ceil(30 n / lambda)` generations
    /// and all f-values of the current one span less than this.
    #[serde(with = "exact::float")]
    pub tol_fun: f64,
    /// TolX: restart when `sigma * max(|pc_i|, sqrt(C_ii)) < tol_x * sigma0` for every i.
    #[serde(with = "exact::float")]
    pub tol_x: f64,
    /// Restart when the condition number of C exceeds this.
    #[serde(with = "exact::float")]
    pub max_condition: f64,
}

impl CmaEsSettings {
    /// pycma-like defaults for a start point and step size: default population, active CMA, IPOP
    /// restarts, tol_fun 1e-12, tol_x 1e-11, condition 1e14, unbounded.
    pub fn new(start: Start, sigma0: f64) -> Self {
        CmaEsSettings {
            population: None,
            sigma0,
            start,
            domain: None,
            reflect_into_domain: false,
            population_increase: 2.0,
            active: true,
            max_restarts: None,
            tol_fun: 1e-12,
            tol_x: 1e-11,
            max_condition: 1e14,
        }
    }
}

impl crate::validate::Validate for CmaEsSettings {
    /// Checks the step size, the population and its growth at restarts, with their keys in
    /// `[calibrate.cma_es]` (`sigma0`, `population`, `population_increase`;
    /// [`crate::validate`]). How the settings fit a problem (a start point or domain of the
    /// genome's length) is [`CmaEs::new`]'s to check.
    fn validate(&self) -> crate::validate::Checked {
        crate::validate::positive("sigma0", self.sigma0)?;
        if let Some(lambda) = self.population {
            crate::validate::at_least("population", lambda, 2)?;
        }
        if self.population_increase.is_nan() || self.population_increase < 1.0 {
            return Err(crate::validate::SettingsError::new(
                "population_increase",
                format!("expected a factor >= 1, found {}", self.population_increase),
            ));
        }
        Ok(())
    }
}

impl CmaEsSettings {
    /// docs/model.md section 7's CMA-ES: population 120, sigma0 0.5, x0 uniform in `domain` at every
    /// (re)start, IPOP restarts; the search itself is unbounded (the domain only places x0).
    pub fn paper(domain: Bounds) -> Self {
        let mut settings = CmaEsSettings::new(Start::Uniform, 0.5);
        settings.population = Some(120);
        settings.domain = Some(domain);
        settings
    }
}

/// Why a CMA-ES run (between restarts) stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// f-values flat within `tol_fun`.
    TolFun,
    /// Steps smaller than `tol_x * sigma0`.
    TolX,
    /// Median and best f-values did not improve over the stagnation window.
    Stagnation,
    /// Condition number of C above `max_condition`.
    Condition,
    /// A step of 0.1 sigma along a principal axis leaves the mean unchanged.
    NoEffectAxis,
    /// A step of 0.2 sigma along a coordinate leaves the mean unchanged.
    NoEffectCoord,
    /// sigma grew by more than 1e20 (an unbounded objective, or divergence).
    TolUpSigma,
    /// Non-finite or non-positive-definite state.
    Numerical,
}

/// A restart record: how many evaluations the run had made when the search stopped, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stop {
    /// Evaluations told to CMA-ES so far, all restarts together.
    pub evaluations: u64,
    /// Population of the search that stopped.
    pub population: usize,
    /// Why.
    pub reason: StopReason,
}

/// Strategy parameters that depend only on n and lambda (Hansen's tutorial, table 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Strategy {
    lambda: usize,
    mu: usize,
    #[serde(with = "exact::floats")]
    weights: Vec<f64>,
    #[serde(with = "exact::float")]
    mueff: f64,
    #[serde(with = "exact::float")]
    cc: f64,
    #[serde(with = "exact::float")]
    cs: f64,
    #[serde(with = "exact::float")]
    c1: f64,
    #[serde(with = "exact::float")]
    cmu: f64,
    #[serde(with = "exact::float")]
    damps: f64,
    #[serde(with = "exact::float")]
    chi_n: f64,
    /// Evaluations between eigendecompositions (purecma's lazy gap).
    #[serde(with = "exact::float")]
    eigen_gap: f64,
}

impl Strategy {
    /// Hansen's 2016 tutorial, equations 49 to 56; with `active`, the worst `lambda - mu` samples
    /// get the negative weights of active CMA (pycma's default, `CMA_active`).
    fn new(n: usize, lambda: usize, active: bool) -> Self {
        let nf = n as f64;
        let mu = lambda / 2;
        let raw: Vec<f64> =
            (1..=lambda).map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln()).collect();
        let positive: f64 = raw[..mu].iter().sum();
        let mueff = positive.powi(2) / raw[..mu].iter().map(|w| w * w).sum::<f64>();
        let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        let cs = (mueff + 2.0) / (nf + mueff + 5.0);
        let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
        let cmu =
            (1.0 - c1 - 1e-8).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
        let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        let eigen_gap = 0.5 * lambda as f64 / ((c1 + cmu) * nf);
        let mut weights: Vec<f64> = raw[..mu].iter().map(|w| w / positive).collect();
        let negative = &raw[mu..];
        if active && !negative.is_empty() && negative.iter().any(|w| *w < 0.0) {
            let negative_sum: f64 = negative.iter().filter(|w| **w < 0.0).map(|w| -w).sum();
            let mueff_minus =
                negative.iter().sum::<f64>().powi(2) / negative.iter().map(|w| w * w).sum::<f64>();
            let alpha = (1.0 + c1 / cmu)
                .min(1.0 + 2.0 * mueff_minus / (mueff + 2.0))
                .min((1.0 - c1 - cmu) / (nf * cmu));
            weights.extend(negative.iter().map(|w| {
                if *w < 0.0 {
                    alpha * w / negative_sum
                } else {
                    0.0
                }
            }));
        }
        Strategy { lambda, mu, weights, mueff, cc, cs, c1, cmu, damps, chi_n, eigen_gap }
    }
}

/// CMA-ES with restarts, as an [`Emitter`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CmaEs {
    settings: CmaEsSettings,
    n: usize,
    strategy: Strategy,
    #[serde(with = "exact::floats")]
    mean: Vec<f64>,
    #[serde(with = "exact::float")]
    sigma: f64,
    /// Covariance matrix, row-major; only the upper triangle is kept current between
    /// eigendecompositions.
    #[serde(with = "exact::floats")]
    covariance: Vec<f64>,
    /// Eigenvectors of C, one per row (B transposed).
    #[serde(with = "exact::floats")]
    axes: Vec<f64>,
    /// Square roots of the eigenvalues of C (D).
    #[serde(with = "exact::floats")]
    scales: Vec<f64>,
    #[serde(with = "exact::floats")]
    path_c: Vec<f64>,
    #[serde(with = "exact::floats")]
    path_sigma: Vec<f64>,
    generation: u64,
    /// Evaluations of the current search (since the last restart).
    search_evaluations: u64,
    eigen_evaluations: u64,
    #[serde(with = "exact::floats")]
    best_history: Vec<f64>,
    #[serde(with = "exact::floats")]
    median_history: Vec<f64>,
    started: bool,
    restart_pending: bool,
    restarts: u64,
    total_evaluations: u64,
    stops: Vec<Stop>,
    /// The samples of the last `ask`: standard normal z and genotype x.
    #[serde(with = "exact::float_rows")]
    pending_z: Vec<Vec<f64>>,
    #[serde(with = "exact::float_rows")]
    pending_x: Vec<Vec<f64>>,
    last_generation: Vec<Member>,
}

impl CmaEs {
    /// CMA-ES on genomes of `dimension` numbers, with checked settings ([`Valid`]). Errors
    /// when they do not fit the problem: a start point of another length, a uniform start or
    /// reflection without a domain, or a domain of another dimension.
    pub fn new(settings: Valid<CmaEsSettings>, dimension: usize) -> crate::Result<Self> {
        let settings = settings.into_inner();
        let n = dimension;
        if n == 0 {
            return Err(Error::Usage("CMA-ES: the genome needs at least one number".into()));
        }
        // The default population, 4 + floor(3 ln n), is at least 4; a set one is checked.
        let lambda = settings.population.unwrap_or(4 + (3.0 * (n as f64).ln()).floor() as usize);
        match &settings.start {
            Start::Point(x) if x.len() != n => {
                return Err(Error::Usage(format!(
                    "CMA-ES: start point has {} numbers, the genome {n}",
                    x.len()
                )))
            }
            Start::Uniform if settings.domain.is_none() => {
                return Err(Error::Usage("CMA-ES: a uniform start needs a domain".into()))
            }
            _ => {}
        }
        if settings.reflect_into_domain && settings.domain.is_none() {
            return Err(Error::Usage("CMA-ES: reflect_into_domain needs a domain".into()));
        }
        if let Some(d) = &settings.domain {
            d.check_dimension(n, "CMA-ES")?;
        }
        Ok(CmaEs {
            strategy: Strategy::new(n, lambda, settings.active),
            settings,
            n,
            mean: vec![0.0; n],
            sigma: 0.0,
            covariance: Vec::new(),
            axes: Vec::new(),
            scales: Vec::new(),
            path_c: Vec::new(),
            path_sigma: Vec::new(),
            generation: 0,
            search_evaluations: 0,
            eigen_evaluations: 0,
            best_history: Vec::new(),
            median_history: Vec::new(),
            started: false,
            restart_pending: false,
            restarts: 0,
            total_evaluations: 0,
            stops: Vec::new(),
            pending_z: Vec::new(),
            pending_x: Vec::new(),
            last_generation: Vec::new(),
        })
    }

    /// The current population size lambda.
    pub fn population_size(&self) -> usize {
        self.strategy.lambda
    }

    /// The current step size sigma.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// The current mean.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// Number of restarts so far.
    pub fn restarts(&self) -> u64 {
        self.restarts
    }

    /// Every stop so far, with its reason.
    pub fn stops(&self) -> &[Stop] {
        &self.stops
    }

    fn begin_search(&mut self, rng: &mut Rng) {
        let n = self.n;
        self.mean = match (&self.settings.start, &self.settings.domain) {
            (Start::Point(x), _) => x.clone(),
            (Start::Uniform, Some(d)) => d.sample(rng),
            (Start::Uniform, None) => vec![0.0; n],
        };
        self.sigma = self.settings.sigma0;
        self.covariance = identity(n);
        self.axes = identity(n);
        self.scales = vec![1.0; n];
        self.path_c = vec![0.0; n];
        self.path_sigma = vec![0.0; n];
        self.generation = 0;
        self.search_evaluations = 0;
        self.eigen_evaluations = 0;
        self.best_history.clear();
        self.median_history.clear();
        self.started = true;
        self.restart_pending = false;
    }

    fn stop(&mut self, reason: StopReason) {
        self.stops.push(Stop {
            evaluations: self.total_evaluations,
            population: self.strategy.lambda,
            reason,
        });
        self.restart_pending = true;
    }

    /// `sum_j coefficients[j] * axis_j`, the axes being the rows of `self.axes`.
    fn combine_axes(&self, coefficients: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut out = vec![0.0; n];
        for (j, &c) in coefficients.iter().enumerate() {
            for (o, a) in out.iter_mut().zip(&self.axes[j * n..(j + 1) * n]) {
                *o += c * a;
            }
        }
        out
    }

    fn update_distribution(&mut self, fitness: &[f64]) {
        let n = self.n;
        let s = self.strategy.clone();
        let mut order: Vec<usize> = (0..fitness.len()).collect();
        order.sort_by(|&a, &b| fitness[a].total_cmp(&fitness[b]).then(a.cmp(&b)));

        let old_mean = self.mean.clone();
        let mut new_mean = vec![0.0; n];
        let mut z_w = vec![0.0; n];
        for (w, &k) in s.weights[..s.mu].iter().zip(&order) {
            for j in 0..n {
                new_mean[j] += w * self.pending_x[k][j];
                z_w[j] += w * self.pending_z[k][j];
            }
        }
        let y_w: Vec<f64> =
            new_mean.iter().zip(&old_mean).map(|(m, o)| (m - o) / self.sigma).collect();
        self.mean = new_mean;

        // C^(-1/2) y_w = B D^-1 B^T B D z_w = B z_w (B and D have not changed since sampling).
        let whitened = self.combine_axes(&z_w);
        let norm_cs = (s.cs * (2.0 - s.cs) * s.mueff).sqrt();
        for (p, v) in self.path_sigma.iter_mut().zip(&whitened) {
            *p = (1.0 - s.cs) * *p + norm_cs * v;
        }
        let ps_norm = norm(&self.path_sigma);
        let g = (self.generation + 1) as f64;
        let hsig = ps_norm / (1.0 - (1.0 - s.cs).powf(2.0 * g)).sqrt() / s.chi_n
            < 1.4 + 2.0 / (n as f64 + 1.0);
        let norm_cc = (s.cc * (2.0 - s.cc) * s.mueff).sqrt();
        for (p, y) in self.path_c.iter_mut().zip(&y_w) {
            *p = (1.0 - s.cc) * *p + if hsig { norm_cc * y } else { 0.0 };
        }

        // C = (1 - c1 - cmu sum w + (1 - hsig) c1 cc (2 - cc)) C + c1 pc pc^T + cmu sum w° y y^T
        // (tutorial eq. 47; w° = w n / |C^(-1/2) y|^2 = w n / |z|^2 for the negative weights),
        // upper triangle only.
        let weight_sum: f64 = s.weights.iter().sum();
        let decay =
            1.0 - s.c1 - s.cmu * weight_sum + if hsig { 0.0 } else { s.c1 * s.cc * (2.0 - s.cc) };
        let ranked: Vec<(f64, Vec<f64>)> = s
            .weights
            .iter()
            .zip(&order)
            .map(|(&w, &k)| {
                let w = if w < 0.0 {
                    w * n as f64 / norm(&self.pending_z[k]).powi(2).max(1e-300)
                } else {
                    w
                };
                let y = self.pending_x[k]
                    .iter()
                    .zip(&old_mean)
                    .map(|(x, m)| (x - m) / self.sigma)
                    .collect();
                (w, y)
            })
            .collect();
        update_covariance(&mut self.covariance, n, decay, s.c1, &self.path_c, s.cmu, &ranked);

        self.sigma *= ((s.cs / s.damps) * (ps_norm / s.chi_n - 1.0)).min(1.0).exp();

        // Flat fitness: escape by enlarging sigma (cmaes.m).
        let k = (s.lambda / 2).min(1 + s.lambda.div_ceil(4));
        if fitness[order[0]] == fitness[order[k.min(s.lambda - 1)]] {
            self.sigma *= (0.2 + s.cs / s.damps).exp();
        }

        self.generation += 1;
        self.search_evaluations += s.lambda as u64;
        self.best_history.push(fitness[order[0]]);
        self.median_history.push(median(fitness));

        if (self.search_evaluations - self.eigen_evaluations) as f64 > s.eigen_gap {
            self.eigen_evaluations = self.search_evaluations;
            if !self.decompose() {
                self.stop(StopReason::Numerical);
                return;
            }
        }
        if let Some(reason) = self.termination(fitness, &order) {
            self.stop(reason);
        }
    }

    /// Symmetrises C from its upper triangle and refreshes B and D; false if C is not positive
    /// definite or not finite.
    fn decompose(&mut self) -> bool {
        let n = self.n;
        for i in 0..n {
            for j in 0..i {
                self.covariance[i * n + j] = self.covariance[j * n + i];
            }
        }
        if self.covariance.iter().any(|c| !c.is_finite()) {
            return false;
        }
        let eig = symmetric_eigen(&self.covariance, n);
        if eig.values[0] <= 0.0 {
            return false;
        }
        self.scales = eig.values.iter().map(|v| v.sqrt()).collect();
        // The old axes' memory serves the next decomposition (see `linalg::scratch`).
        super::linalg::recycle(std::mem::replace(&mut self.axes, eig.vectors));
        true
    }

    fn termination(&self, fitness: &[f64], order: &[usize]) -> Option<StopReason> {
        let n = self.n;
        let s = &self.strategy;
        if !self.sigma.is_finite() || self.mean.iter().any(|m| !m.is_finite()) {
            return Some(StopReason::Numerical);
        }
        let (min_d, max_d) =
            self.scales.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &d| (lo.min(d), hi.max(d)));
        if (max_d / min_d).powi(2) > self.settings.max_condition {
            return Some(StopReason::Condition);
        }
        let window = 10 + (30 * n).div_ceil(s.lambda);
        if self.best_history.len() >= window {
            let recent = &self.best_history[self.best_history.len() - window..];
            let current = fitness[order[order.len() - 1]] - fitness[order[0]];
            if span(recent) < self.settings.tol_fun && current < self.settings.tol_fun {
                return Some(StopReason::TolFun);
            }
        }
        let tol_x = self.settings.tol_x * self.settings.sigma0;
        if (0..n).all(|i| {
            self.sigma * self.path_c[i].abs().max(self.covariance[i * n + i].sqrt()) < tol_x
        }) {
            return Some(StopReason::TolX);
        }
        if self.sigma * max_d > 1e20 * self.settings.sigma0 {
            return Some(StopReason::TolUpSigma);
        }
        if self.stagnated() {
            return Some(StopReason::Stagnation);
        }
        let axis = (self.generation as usize) % n;
        let step = 0.1 * self.sigma * self.scales[axis];
        if (0..n).all(|j| self.mean[j] == self.mean[j] + step * self.axes[axis * n + j]) {
            return Some(StopReason::NoEffectAxis);
        }
        if (0..n).any(|j| {
            self.mean[j] == self.mean[j] + 0.2 * self.sigma * self.covariance[j * n + j].sqrt()
        }) {
            return Some(StopReason::NoEffectCoord);
        }
        None
    }

    /// Stagnation as in Auger & Hansen's BBOB runs: over the last 20 % of the generations (at least
    /// `120 + 30 n / lambda`, at most 20 000), the medians of the most recent 30 % of both the best
    /// and the median f-values are no better than those of the first 30 %.
    fn stagnated(&self) -> bool {
        let g = self.best_history.len();
        let minimum = 120 + (30 * self.n).div_ceil(self.strategy.lambda);
        let window = ((0.2 * g as f64) as usize).clamp(minimum, 20_000);
        if g < window {
            return false;
        }
        let part = ((0.3 * window as f64) as usize).max(1);
        let not_better = |h: &[f64]| {
            let h = &h[g - window..];
            median(&h[window - part..]) >= median(&h[..part])
        };
        not_better(&self.best_history) && not_better(&self.median_history)
    }
}

impl Emitter for CmaEs {
    fn ask(&mut self, _: Option<&CvtArchive>, rng: &mut Rng) -> crate::Result<Vec<Vec<f64>>> {
        if !self.started {
            self.begin_search(rng);
        } else if self.restart_pending {
            if self.settings.max_restarts.is_some_and(|m| self.restarts >= m) {
                return Ok(Vec::new());
            }
            self.restarts += 1;
            let lambda =
                (self.strategy.lambda as f64 * self.settings.population_increase).round() as usize;
            self.strategy = Strategy::new(self.n, lambda, self.settings.active);
            self.begin_search(rng);
        }
        let n = self.n;
        let lambda = self.strategy.lambda;
        self.pending_z =
            (0..lambda).map(|_| (0..n).map(|_| rng.sample(StandardNormal)).collect()).collect();
        self.pending_x = Vec::with_capacity(lambda);
        for y in scale_and_rotate(&self.axes, &self.scales, &self.pending_z, n) {
            self.pending_x
                .push(self.mean.iter().zip(&y).map(|(m, v)| m + self.sigma * v).collect());
        }
        let mut out = self.pending_x.clone();
        if let (true, Some(domain)) = (self.settings.reflect_into_domain, &self.settings.domain) {
            for x in out.iter_mut() {
                domain.reflect(x);
            }
        }
        Ok(out)
    }

    fn tell(
        &mut self,
        genomes: &[Vec<f64>],
        evaluations: &[Evaluation],
        first_index: u64,
        _: &mut Rng,
    ) {
        self.total_evaluations += evaluations.len() as u64;
        self.last_generation = genomes
            .iter()
            .zip(evaluations)
            .enumerate()
            .map(|(i, (g, e))| Member {
                index: first_index + i as u64,
                genome: g.clone(),
                evaluation: e.clone(),
            })
            .collect();
        // A generation cut short by the budget is the run's last: nothing left to adapt.
        if evaluations.len() == self.strategy.lambda {
            let fitness: Vec<f64> = evaluations
                .iter()
                .map(|e| if e.objective.is_nan() { f64::INFINITY } else { -e.objective })
                .collect();
            self.update_distribution(&fitness);
        }
        self.pending_z.clear();
        self.pending_x.clear();
    }

    fn population(&self) -> Vec<Member> {
        self.last_generation.clone()
    }

    fn log(&self) -> Vec<(String, f64)> {
        let (lo, hi) =
            self.scales.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &d| (lo.min(d), hi.max(d)));
        vec![
            ("sigma".into(), self.sigma),
            ("population".into(), self.strategy.lambda as f64),
            ("restarts".into(), self.restarts as f64),
            ("axis_ratio".into(), hi / lo),
        ]
    }
}

fn identity(n: usize) -> Vec<f64> {
    let mut m = vec![0.0; n * n];
    for i in 0..n {
        m[i * n + i] = 1.0;
    }
    m
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn span(v: &[f64]) -> f64 {
    let (lo, hi) =
        v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
    hi - lo
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn strategy_weights_follow_hansens_tutorial() {
        let s = Strategy::new(10, 10, true);
        assert_eq!((s.mu, s.weights.len()), (5, 10));
        let positive: f64 = s.weights[..5].iter().sum();
        assert!((positive - 1.0).abs() < 1e-15);
        // mu_eff of lambda = 10 (Hansen's tutorial, table 1 gives 3.17).
        assert!((s.mueff - 3.1672).abs() < 1e-4, "{}", s.mueff);
        assert!(s.weights[..5].windows(2).all(|w| w[0] > w[1]));
        assert!(s.weights[5..].iter().all(|w| *w <= 0.0));
        let alpha = (1.0 + s.c1 / s.cmu).min((1.0 - s.c1 - s.cmu) / (10.0 * s.cmu));
        let negative: f64 = s.weights[5..].iter().sum();
        assert!(negative < 0.0 && -negative <= alpha + 1e-12);
        assert_eq!(Strategy::new(10, 10, false).weights.len(), 5);
    }

    fn sphere_evaluations(genomes: &[Vec<f64>]) -> Vec<Evaluation> {
        genomes
            .iter()
            .map(|x| Evaluation::new(-x.iter().map(|v| v * v).sum::<f64>(), vec![]))
            .collect()
    }

    fn checked(settings: CmaEsSettings) -> Valid<CmaEsSettings> {
        crate::validate::Validate::check(settings).unwrap()
    }

    #[test]
    fn settings_that_fail_their_check_name_the_key() {
        use crate::validate::Validate;
        let mut s = CmaEsSettings::new(Start::Point(vec![0.0; 3]), 0.0);
        assert_eq!(s.clone().check().unwrap_err().key, "sigma0");
        s.sigma0 = 1.0;
        s.population_increase = f64::NAN;
        assert_eq!(s.check().unwrap_err().key, "population_increase");
    }

    #[test]
    fn a_generation_cut_short_leaves_the_distribution_unchanged() {
        let mut cma =
            CmaEs::new(checked(CmaEsSettings::new(Start::Point(vec![1.0; 4]), 0.3)), 4).unwrap();
        let mut rng = Rng::seed_from_u64(1);
        let genomes = cma.ask(None, &mut rng).unwrap();
        let before = (cma.mean.clone(), cma.sigma, cma.covariance.clone());
        cma.tell(&genomes[..3], &sphere_evaluations(&genomes[..3]), 0, &mut rng);
        assert_eq!((cma.mean.clone(), cma.sigma, cma.covariance.clone()), before);
        assert_eq!(cma.population().len(), 3);
    }

    #[test]
    fn nan_evaluations_rank_last() {
        let mut cma =
            CmaEs::new(checked(CmaEsSettings::new(Start::Point(vec![0.0; 3]), 1.0)), 3).unwrap();
        let mut rng = Rng::seed_from_u64(2);
        let genomes = cma.ask(None, &mut rng).unwrap();
        let mut evaluations = sphere_evaluations(&genomes);
        evaluations[0].objective = f64::NAN;
        evaluations[2].objective = f64::NAN;
        cma.tell(&genomes, &evaluations, 0, &mut rng);
        let best_valid = evaluations
            .iter()
            .filter(|e| !e.objective.is_nan())
            .map(|e| -e.objective)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(cma.best_history, vec![best_valid]);
        // The median of the 7 ranked values, two of them NaN (ranked as +inf), is finite.
        assert!(cma.median_history[0].is_finite());
    }

    #[test]
    fn paper_settings_start_uniformly_with_120_samples() {
        let domain = Bounds::uniform(232, -1.0, 1.0).unwrap();
        let mut cma = CmaEs::new(checked(CmaEsSettings::paper(domain)), 232).unwrap();
        let genomes = cma.ask(None, &mut Rng::seed_from_u64(0)).unwrap();
        assert_eq!((genomes.len(), genomes[0].len()), (120, 232));
        assert!(cma.mean().iter().all(|m| (-1.0..1.0).contains(m)));
        assert_eq!(cma.sigma(), 0.5);
    }

    #[test]
    fn lambda_defaults_to_four_plus_three_log_n() {
        let cma =
            CmaEs::new(checked(CmaEsSettings::new(Start::Point(vec![0.0; 40]), 1.0)), 40).unwrap();
        assert_eq!(cma.population_size(), 15);
        let bad = CmaEs::new(checked(CmaEsSettings::new(Start::Uniform, 1.0)), 3);
        assert!(bad.is_err(), "a uniform start without a domain must be refused");
    }
}
