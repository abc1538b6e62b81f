//! Batch training and the leave-one-out choice of smoothing.

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::config::{DcsConfig, DcsError, ErrorTarget, Support};
use super::network::{Dcs, Phase, check_vector};
use super::report::{FitReport, StopReason};
use super::scaling::InputScaling;

/// Checks a training set and returns `(input_dim, output_dim)`.
fn check_data<I: AsRef<[f64]>, O: AsRef<[f64]>>(
    inputs: &[I],
    outputs: &[O],
    what: &'static str,
    need: usize,
) -> Result<(usize, usize), DcsError> {
    if inputs.len() != outputs.len() {
        return Err(DcsError::LengthMismatch {
            inputs: inputs.len(),
            outputs: outputs.len(),
        });
    }
    if inputs.len() < need {
        return Err(DcsError::TooFewSamples {
            what,
            need,
            got: inputs.len(),
        });
    }
    let n = inputs[0].as_ref().len();
    let m = outputs[0].as_ref().len();
    if n == 0 {
        return Err(DcsError::ZeroDimension { what: "input" });
    }
    if m == 0 {
        return Err(DcsError::ZeroDimension { what: "output" });
    }
    for (i, (x, y)) in inputs.iter().zip(outputs).enumerate() {
        check_vector(x.as_ref(), n, &|| format!("input {i}"))?;
        check_vector(y.as_ref(), m, &|| format!("output {i}"))?;
    }
    Ok((n, m))
}

/// Root mean square of `||y - mean(y)||`.
fn spread(ys: &[Vec<f64>]) -> f64 {
    let m = ys.first().map_or(0, Vec::len);
    // Sample counts are far below 2^53.
    #[allow(clippy::cast_precision_loss)]
    let count = ys.len().max(1) as f64;
    let mut mean = vec![0.0; m];
    for y in ys {
        for (a, v) in mean.iter_mut().zip(y) {
            *a += v / count;
        }
    }
    let ss: f64 = ys
        .iter()
        .map(|y| {
            y.iter()
                .zip(&mean)
                .map(|(v, a)| (v - a) * (v - a))
                .sum::<f64>()
        })
        .sum();
    (ss / count).sqrt()
}

/// Trains a network on `(inputs[i], outputs[i])` in batch.
///
/// The inputs' per-dimension range is mapped onto [0, 1] ([`InputScaling::fit`],
/// stored with the network). Then epochs: the samples in an order shuffled by a
/// ChaCha8 generator seeded with `seed`, one [`Dcs::train_one`] step each
/// (growth included), each epoch followed by the least-squares solve of the
/// output layer ([`DcsConfig::least_squares_outputs`]), until the training
/// RMS error reaches [`DcsConfig::target_error`], the network reaches
/// [`DcsConfig::max_units`] or as many units as samples, or
/// [`DcsConfig::max_epochs`] pass. Unless the
/// target was reached, either a final least-squares solve or, without it,
/// [`DcsConfig::settle_epochs`] epochs of the delta rule alone follow.
/// Deterministic: the same
/// data, configuration and seed give the same network bit for bit.
///
/// Cost per epoch: `O(samples · units · (input_dim + output_dim))` for the
/// steps, plus a least-squares solve in `units` unknowns (`units · (1 +
/// input_dim)` for local linear maps).
pub fn fit<I: AsRef<[f64]>, O: AsRef<[f64]>>(
    inputs: &[I],
    outputs: &[O],
    config: &DcsConfig,
    seed: u64,
) -> Result<Dcs, DcsError> {
    config.validate()?;
    let (_, m) = check_data(inputs, outputs, "fit", 1)?;
    let scaling = InputScaling::fit(inputs);
    let xs: Vec<Vec<f64>> = inputs
        .iter()
        .map(|x| scaling.normalise(x.as_ref()))
        .collect();
    let ys: Vec<Vec<f64>> = outputs.iter().map(|y| y.as_ref().to_vec()).collect();
    let mut net = Dcs::new_online_scaled(scaling, m, *config)?;
    let output_spread = spread(&ys);
    let target_rms = config.target_error.threshold(output_spread);
    // Sample counts are far below 2^53.
    #[allow(clippy::cast_precision_loss)]
    let count = xs.len() as f64;
    let rms = |net: &Dcs| (net.sum_squared_error(&xs, &ys) / count).sqrt();

    // More units than samples cannot help: at one unit per sample the network
    // already interpolates them (dcs.md, "With few demonstrations").
    let cap = config.max_units.min(xs.len().max(2));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut order: Vec<usize> = (0..xs.len()).collect();
    let mut stop = StopReason::EpochLimit;
    let mut epochs = 0;
    for _ in 0..config.max_epochs {
        order.shuffle(&mut rng);
        for &i in &order {
            net.step(&xs[i], &ys[i], Phase::Full, cap);
        }
        epochs += 1;
        if config.least_squares_outputs {
            net.solve_outputs(&xs, &ys);
        }
        if net.len() >= 2 && rms(&net) <= target_rms {
            stop = StopReason::TargetReached;
            break;
        }
        if net.len() >= cap {
            stop = StopReason::UnitCap;
            break;
        }
    }
    let mut settle_epochs = 0;
    if stop != StopReason::TargetReached && !config.least_squares_outputs {
        for _ in 0..config.settle_epochs {
            order.shuffle(&mut rng);
            for &i in &order {
                net.step(&xs[i], &ys[i], Phase::OutputsOnly, cap);
            }
            settle_epochs += 1;
            if rms(&net) <= target_rms {
                break;
            }
        }
    }
    let least_squares = config.least_squares_outputs && net.solve_outputs(&xs, &ys);
    // A failed final solve leaves the delta rule's outputs, which were already
    // used for the last checks; nothing else to undo.
    let report = FitReport {
        samples: xs.len(),
        epochs,
        settle_epochs,
        steps: net.steps(),
        units: net.len(),
        train_rms: rms(&net),
        target_rms,
        output_spread,
        stop,
        least_squares,
    };
    net.set_fit_report(report);
    Ok(net)
}

/// The settings that decide how smooth a fitted network is (dcs.md, "With few
/// demonstrations"): the Gaussian widths, which units blend, the unit bound and
/// the stopping error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Smoothing {
    /// [`DcsConfig::width_factor`].
    pub width_factor: f64,
    /// [`DcsConfig::support`].
    pub support: Support,
    /// [`DcsConfig::max_units`].
    pub max_units: usize,
    /// [`DcsConfig::target_error`].
    pub target_error: ErrorTarget,
}

impl Smoothing {
    /// The smoothing settings of a configuration.
    pub fn of(config: &DcsConfig) -> Self {
        Self {
            width_factor: config.width_factor,
            support: config.support,
            max_units: config.max_units,
            target_error: config.target_error,
        }
    }

    /// `config` with these settings.
    pub fn apply(&self, config: &DcsConfig) -> DcsConfig {
        DcsConfig {
            width_factor: self.width_factor,
            support: self.support,
            max_units: self.max_units,
            target_error: self.target_error,
            ..*config
        }
    }

    /// Every combination of the given values, in order (width factors vary
    /// slowest).
    pub fn grid(
        width_factors: &[f64],
        supports: &[Support],
        max_units: &[usize],
        targets: &[ErrorTarget],
    ) -> Vec<Smoothing> {
        let mut out = Vec::new();
        for &width_factor in width_factors {
            for &support in supports {
                for &max_units in max_units {
                    for &target_error in targets {
                        out.push(Smoothing {
                            width_factor,
                            support,
                            max_units,
                            target_error,
                        });
                    }
                }
            }
        }
        out
    }
}

/// One candidate's leave-one-out score.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SmoothingScore {
    /// The candidate.
    pub smoothing: Smoothing,
    /// Root mean square over the samples of `||y_i - F_{-i}(x_i)||`, `F_{-i}`
    /// the network fitted without sample `i`.
    pub loo_rms: f64,
}

/// What [`choose_smoothing`] chose, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SmoothingChoice {
    /// The candidate of smallest leave-one-out error (the first of equals).
    pub chosen: Smoothing,
    /// The configuration with the chosen settings, ready for [`fit`].
    pub config: DcsConfig,
    /// Every candidate's score, in the order given.
    pub scores: Vec<SmoothingScore>,
}

/// Chooses the smoothing by leave-one-out on the training samples alone
/// (dcs.md: never by looking at test data): for every candidate, fits
/// `samples` networks, each without one sample and with the same `seed`, and
/// scores the error on the left-out sample. Costs `candidates × samples` fits:
/// meant for the few-demonstration case (a handful to a few dozen samples).
pub fn choose_smoothing<I: AsRef<[f64]>, O: AsRef<[f64]>>(
    inputs: &[I],
    outputs: &[O],
    config: &DcsConfig,
    candidates: &[Smoothing],
    seed: u64,
) -> Result<SmoothingChoice, DcsError> {
    if candidates.is_empty() {
        return Err(DcsError::NoCandidates);
    }
    for c in candidates {
        c.apply(config).validate()?;
    }
    check_data(inputs, outputs, "choose_smoothing", 2)?;
    let count = inputs.len();
    let mut scores = Vec::with_capacity(candidates.len());
    let mut xs: Vec<&[f64]> = Vec::with_capacity(count - 1);
    let mut ys: Vec<&[f64]> = Vec::with_capacity(count - 1);
    for c in candidates {
        let cfg = c.apply(config);
        let mut sse = 0.0;
        for left in 0..count {
            xs.clear();
            ys.clear();
            for i in (0..count).filter(|&i| i != left) {
                xs.push(inputs[i].as_ref());
                ys.push(outputs[i].as_ref());
            }
            let net = fit(&xs, &ys, &cfg, seed)?;
            let f = net.predict(inputs[left].as_ref())?;
            sse += f
                .iter()
                .zip(outputs[left].as_ref())
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>();
        }
        // Sample counts are far below 2^53.
        #[allow(clippy::cast_precision_loss)]
        let loo_rms = (sse / count as f64).sqrt();
        scores.push(SmoothingScore {
            smoothing: *c,
            loo_rms,
        });
    }
    let best = scores.iter().enumerate().fold(
        0,
        |b, (i, s)| if s.loo_rms < scores[b].loo_rms { i } else { b },
    );
    let chosen = scores[best].smoothing;
    Ok(SmoothingChoice {
        chosen,
        config: chosen.apply(config),
        scores,
    })
}
