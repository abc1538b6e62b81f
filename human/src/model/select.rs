//! [`Selection::Guarded`]: what generates, chosen on the training demos alone
//! by held-out error of the generated movements, and the bounds of the DCS.
//!
//! Every fold (leave-one-out up to [`LOO_MAX_DEMOS`] demos, else
//! [`FitOptions::inner_folds`] folds) refits the shape model on its training
//! part, so that a held-out demo never shapes the PCA it is measured in, and
//! scores on the held-out demos, with the measure of `cv`
//! ([`eval::trajectory_error`]):
//! - the two baselines, mean fit and nearest;
//! - the nearest demo shrunk towards the mean ([`SHRINK_WEIGHTS`]);
//! - every DCS candidate at every explained-variance level, each bounded as
//!   the final model will be ([`Guard`]).
//!
//! **Choosing** ([`decide`]) is the one-standard-error rule: of the variants
//! whose mean held-out error is within one standard error (of the paired
//! difference) of the lowest, the simplest generates: mean fit, the shrunk
//! nearest demos (most shrunk first), the nearest demo, the DCS variants.
//! **With [`NESTED_MIN_DEMOS`] to [`NESTED_MAX_DEMOS`] demos** the lowest of
//! some forty held-out means is an optimistic estimate, so the choosing itself
//! is judged by nested leave-one-out: without each demo in turn, what would
//! the rule have chosen among every variant, and what between the two
//! baselines alone, and how did that choice do on the demo left out. Every
//! variant is allowed only if choosing among them all was no worse on every
//! demo and better on the mean; otherwise the rule chooses between the
//! baselines. The final model refits the chosen DCS variant (or, when
//! something else generates, the best one, kept for `--method dcs`) on all
//! demos.

use super::eval::{self, trajectory_error};
use super::fit::{Prepared, choose_dcs, prepare, subset};
use super::*;
use crate::human::Components;

/// The explained-variance levels to try: [`GUARD_LEVELS`] below the option's
/// own, and the option's; `[None]` when the option is not a fraction.
fn levels(opts: &FitOptions) -> Vec<Option<f64>> {
    match opts.shape.components {
        Components::Explained(e) => GUARD_LEVELS
            .iter()
            .copied()
            .filter(|l| *l < e)
            .chain([e])
            .map(Some)
            .collect(),
        Components::Count(_) | Components::All => vec![None],
    }
}

/// The components of `pca` that explain `level` of the variance (all of them
/// for `None`).
fn components_for(pca: &crate::human::Pca, level: Option<f64>) -> usize {
    let Some(level) = level else {
        return pca.len();
    };
    let mut sum = 0.0;
    for (k, e) in pca.explained.iter().enumerate() {
        sum += e;
        if sum >= level - 1e-12 {
            return k + 1;
        }
    }
    pca.len()
}

/// The guard of `model` with `components` DCS outputs (coefficient bounds from
/// the training demos, the spacing of their constraints), choosing `method`.
fn guard_for(
    model: &HumanModel,
    method: Method,
    components: usize,
    explained: Option<f64>,
) -> Guard {
    let q = model.shape.pca.len();
    let (mut lower, mut upper) = (vec![f64::INFINITY; q], vec![f64::NEG_INFINITY; q]);
    for t in &model.training {
        for (k, b) in t.coefficients.iter().enumerate().take(q) {
            lower[k] = lower[k].min(*b);
            upper[k] = upper[k].max(*b);
        }
    }
    for (lo, hi) in lower.iter_mut().zip(&mut upper) {
        let m = GUARD_MARGIN * (*hi - *lo);
        *lo -= m;
        *hi += m;
    }
    let xs: Vec<Vec<f64>> = model
        .training
        .iter()
        .map(|t| model.input_scaling.normalise(&t.constraints))
        .collect();
    let mut gaps: Vec<f64> = xs
        .iter()
        .enumerate()
        .map(|(i, a)| {
            xs.iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, b)| sq_err(a, b))
                .fold(f64::INFINITY, f64::min)
                .sqrt()
        })
        .filter(|d| d.is_finite())
        .collect();
    gaps.sort_by(f64::total_cmp);
    let spacing = gaps.get(gaps.len() / 2).copied().unwrap_or(0.0);
    Guard {
        method,
        components,
        explained,
        shrink: 1.0,
        spacing,
        lower,
        upper,
        folds: 0,
        scores: Vec::new(),
        reason: String::new(),
    }
}

/// From this many demos up to [`NESTED_MAX_DEMOS`], the choosing is judged by
/// nested leave-one-out (4 demos left in the inner folds' training parts).
pub const NESTED_MIN_DEMOS: usize = 5;

/// Up to this many demos, nested leave-one-out.
pub const NESTED_MAX_DEMOS: usize = 10;

/// What the held-out `errors` choose (in the order of [`Variant`]s: mean fit,
/// nearest, the shrunk nearest demos, the DCS variants; or the first two
/// alone): the one-standard-error rule. Of the variants whose mean is within
/// one standard error of the paired difference from the lowest mean, the
/// simplest: mean fit, then the nearest demo shrunk the most, …, the nearest
/// demo itself, then the DCS variants in their order (fewer components
/// first). With a handful of demos the held-out means are noisy, and the
/// simpler answer is the safer one when the data cannot tell them apart.
fn decide(errors: &[Vec<f64>]) -> usize {
    let best = (0..errors.len()).fold(0, |b, k| {
        if mean(&errors[k]) < mean(&errors[b]) {
            k
        } else {
            b
        }
    });
    let shrunk = 2..errors.len().min(2 + SHRINK_WEIGHTS.len());
    let simplest_first = std::iter::once(0)
        .chain(shrunk)
        .chain(std::iter::once(1))
        .chain(2 + SHRINK_WEIGHTS.len()..errors.len());
    let bound = |k: usize| mean(&errors[best]) + paired_se(&errors[k], &errors[best]);
    simplest_first
        .filter(|&k| k < errors.len())
        .find(|&k| k == best || mean(&errors[k]) <= bound(k))
        .unwrap_or(best)
}

/// A variant scored: a baseline, a shrunk nearest demo, or a DCS setting at
/// an explained-variance level.
#[derive(Clone, Copy)]
enum Variant {
    MeanFit,
    Nearest,
    Shrunk(f64),
    Dcs {
        level: Option<f64>,
        candidate: Candidate,
    },
}

impl Variant {
    fn score(self, errors: &[f64], paired_se: f64) -> VariantScore {
        let (method, explained, candidate, shrink) = match self {
            Self::MeanFit => (Method::MeanFit, None, None, None),
            Self::Nearest => (Method::Nearest, None, None, None),
            Self::Shrunk(w) => (Method::ShrunkNearest, None, None, Some(w)),
            Self::Dcs { level, candidate } => (Method::Dcs, level, Some(candidate), None),
        };
        VariantScore {
            method,
            explained,
            candidate,
            shrink,
            paired_se,
            mean_error: mean(errors),
            max_error: worst(errors),
        }
    }
}

/// Held-out errors of every variant (one per demo, in the same order for
/// every variant).
fn held_out_errors(
    demos: &DemoSet,
    constraints: Option<&ConstraintTable>,
    opts: &FitOptions,
    variants: &[Variant],
    first: &Candidate,
    folds: usize,
    seed: u64,
) -> Result<Vec<Vec<f64>>, ModelError> {
    let n = demos.len();
    let mut errors = vec![Vec::with_capacity(n); variants.len()];
    for f in 0..folds {
        let train: Vec<usize> = (0..n).filter(|i| i % folds != f).collect();
        let test: Vec<usize> = (0..n).filter(|i| i % folds == f).collect();
        let p = prepare(&subset(demos, &train), constraints, opts)?;
        let q = p.shape.shape.pca.len();
        let mut base = p.assemble(&first.apply(&opts.dcs), Vec::new(), q, opts, seed)?;
        base.guard = Some(guard_for(&base, Method::Nearest, q, None));
        let held = subset(demos, &test);
        let tests = eval::refs(&base, &held)?;
        let mut requests = Vec::with_capacity(tests.len());
        for d in &tests {
            let req = base.request_for(d, constraints)?;
            let (x, _) = base.inputs(&req)?;
            requests.push((req, x));
        }
        for (slot, v) in variants.iter().enumerate() {
            let dcs_model;
            let (model, method) = match *v {
                Variant::MeanFit => (&base, Method::MeanFit),
                Variant::Nearest => (&base, Method::Nearest),
                Variant::Shrunk(w) => {
                    if let Some(g) = base.guard.as_mut() {
                        g.shrink = w;
                    }
                    (&base, Method::ShrunkNearest)
                }
                Variant::Dcs { level, candidate } => {
                    let components = components_for(&base.shape.pca, level);
                    let mut m = p.assemble(
                        &candidate.apply(&opts.dcs),
                        Vec::new(),
                        components,
                        opts,
                        seed,
                    )?;
                    m.guard = Some(guard_for(&m, Method::Dcs, components, level));
                    dcs_model = m;
                    (&dcs_model, Method::Dcs)
                }
            };
            for (d, (req, x)) in tests.iter().zip(&requests) {
                let b = model.coefficients(method, x)?;
                let g = model.place(&b, &req.start, &req.end, None)?;
                errors[slot].push(trajectory_error(model, &g, d)?);
            }
        }
    }
    Ok(errors)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn worst(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

/// The standard error of the mean of `a − b` (paired).
fn paired_se(a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let n = d.len() as f64;
    if n < 2.0 {
        return f64::INFINITY;
    }
    let m = mean(&d);
    (d.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0) / n).sqrt()
}

/// Fits a [`Selection::Guarded`] model (see the [module documentation](self)).
pub(super) fn fit_guarded(
    demos: &DemoSet,
    constraints: Option<&ConstraintTable>,
    prepared: &Prepared,
    opts: &FitOptions,
    seed: u64,
) -> Result<HumanModel, ModelError> {
    let n = demos.len();
    let q = prepared.shape.shape.pca.len();
    let candidates = if opts.candidates.is_empty() {
        vec![Candidate::of(&opts.dcs)]
    } else {
        opts.candidates.clone()
    };
    for c in &candidates {
        c.apply(&opts.dcs).validate()?;
    }
    // Held-out scoring needs a shape model on every training part (3 demos).
    if n < 4 {
        let (config, smoothing) = choose_dcs(&prepared.inputs, &prepared.outputs, opts, seed)?;
        let mut m = prepared.assemble(&config, smoothing, q, opts, seed)?;
        let mut g = guard_for(&m, Method::Dcs, q, None);
        g.reason = format!(
            "{n} demonstrations are too few to hold any out (4 needed): the DCS generates, bounded"
        );
        m.guard = Some(g);
        return Ok(m);
    }
    let folds = if n <= LOO_MAX_DEMOS {
        n
    } else {
        opts.inner_folds.min(n)
    };
    let mut variants = vec![Variant::MeanFit, Variant::Nearest];
    variants.extend(SHRINK_WEIGHTS.iter().map(|&w| Variant::Shrunk(w)));
    let first_dcs = variants.len();
    for level in levels(opts) {
        variants.extend(
            candidates
                .iter()
                .map(|&candidate| Variant::Dcs { level, candidate }),
        );
    }
    let errors = held_out_errors(
        demos,
        constraints,
        opts,
        &variants,
        &candidates[0],
        folds,
        seed,
    )?;
    let full = decide(&errors);
    let base = decide(&errors[..2]);
    // With few demos the lowest of many held-out means is optimistic: judge
    // the choosing itself by nested leave-one-out.
    let nested = if folds == n && (NESTED_MIN_DEMOS..=NESTED_MAX_DEMOS).contains(&n) {
        // What each choosing picks without demo j, scored on demo j (the
        // top-level leave-one-out fold j holds exactly that).
        let picks = (0..n)
            .map(|j| {
                let rest: Vec<usize> = (0..n).filter(|&i| i != j).collect();
                let inner = held_out_errors(
                    &subset(demos, &rest),
                    constraints,
                    opts,
                    &variants,
                    &candidates[0],
                    n - 1,
                    seed,
                )?;
                Ok((errors[decide(&inner)][j], errors[decide(&inner[..2])][j]))
            })
            .collect::<Result<Vec<(f64, f64)>, ModelError>>()?;
        Some(picks.into_iter().unzip::<f64, f64, Vec<f64>, Vec<f64>>())
    } else {
        None
    };
    let chosen = match &nested {
        Some((all, two)) if mean(all) < mean(two) && all.iter().zip(two).all(|(a, b)| a <= b) => {
            full
        }
        Some(_) => base,
        None => full,
    };
    let better = base;
    let mut scores: Vec<VariantScore> = variants
        .iter()
        .zip(&errors)
        .map(|(v, e)| v.score(e, paired_se(e, &errors[better])))
        .collect();
    let best_dcs = (first_dcs..scores.len()).fold(first_dcs, |b, k| {
        if scores[k].mean_error < scores[b].mean_error {
            k
        } else {
            b
        }
    });
    let unit = match prepared.shape.kind {
        DemoKind::Chain => "deg".to_owned(),
        DemoKind::Points => opts.unit.clone(),
    };
    let how = if folds == n {
        format!("leave-one-out over the {n} demonstrations")
    } else {
        format!("{folds}-fold held-out scoring of the {n} demonstrations")
    };
    let describe = |s: &VariantScore| {
        format!(
            "{} {:.3} {unit} (worst {:.3})",
            variant_label(s),
            s.mean_error,
            s.max_error
        )
    };
    let nested_note = match &nested {
        Some((all, two)) => format!(
            "; nested leave-one-out: choosing among every variant {:.3} {unit} (worst {:.3}), between the baselines {:.3} (worst {:.3})",
            mean(all),
            worst(all),
            mean(two),
            worst(two)
        ),
        None => String::new(),
    };
    let reason = if chosen == better {
        format!(
            "by {how} and the one-standard-error rule, {} generates (best DCS: {}; {}){nested_note}",
            describe(&scores[better]),
            describe(&scores[best_dcs]),
            describe(&scores[1 - better])
        )
    } else {
        format!(
            "by {how} and the one-standard-error rule, {} generates, ahead of the baseline {} (the other baseline {}; best DCS {}){nested_note}",
            describe(&scores[chosen]),
            describe(&scores[better]),
            describe(&scores[1 - better]),
            describe(&scores[best_dcs])
        )
    };
    // The DCS of the final model: the chosen variant, or the best one when
    // something else generates (kept for `--method dcs`).
    let dk = if chosen >= first_dcs {
        chosen
    } else {
        best_dcs
    };
    let Variant::Dcs { level, candidate } = variants[dk] else {
        return Err(ModelError::BadModel {
            problem: "the guarded selection lost its DCS variants".into(),
        });
    };
    let components = components_for(&prepared.shape.shape.pca, level);
    let smoothing = vec![CandidateScore {
        candidate,
        inner_rms: None,
    }];
    let mut m = prepared.assemble(
        &candidate.apply(&opts.dcs),
        smoothing,
        components,
        opts,
        seed,
    )?;
    let mut g = guard_for(&m, scores[chosen].method, components, level);
    if let Variant::Shrunk(w) = variants[chosen] {
        g.shrink = w;
    }
    g.folds = folds;
    g.reason = reason;
    let first = scores.remove(chosen);
    scores.insert(0, first);
    g.scores = scores;
    m.guard = Some(g);
    Ok(m)
}

/// A short name of a scored variant, e.g. `explained 0.8, local_linear,
/// nearest 8, width 1.5, ≤ 40 units, target 0.05`.
pub fn variant_label(s: &VariantScore) -> String {
    match (s.method, s.candidate) {
        (Method::Dcs, Some(c)) => {
            let support = match c.support {
                Support::WinnerAndNeighbours => "winner and neighbours".to_owned(),
                Support::Nearest { k } => format!("nearest {k}"),
            };
            let output = match c.output {
                OutputMode::Constant => "constant",
                OutputMode::LocalLinear => "local linear",
            };
            let target = match c.target_error {
                ErrorTarget::Relative(r) => format!("relative error {r}"),
                ErrorTarget::Absolute(a) => format!("error {a}"),
            };
            format!(
                "{}{output}, {support}, width {}, ≤ {} units, stop at {target}",
                s.explained
                    .map(|e| format!("explained {e}, "))
                    .unwrap_or_default(),
                c.width_factor,
                c.max_units
            )
        }
        (Method::MeanFit, _) => "mean_fit".to_owned(),
        (Method::Nearest, _) => "nearest".to_owned(),
        (Method::ShrunkNearest, _) => format!("nearest shrunk by {}", s.shrink.unwrap_or(1.0)),
        (Method::Dcs, None) => "DCS".to_owned(),
    }
}
