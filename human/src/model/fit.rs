//! Fitting a [`HumanModel`]: the shape model on the demos, the constraint
//! vectors, the choice of the DCS settings by training-only cross-validation,
//! and the DCS from constraints to shape parameters.

use super::*;

/// The start and end constraint names of a `dim`-dimensional endpoint.
pub(super) fn endpoint_names(dim: usize) -> Vec<String> {
    let axes = ["x", "y", "z"];
    ["start", "end"]
        .iter()
        .flat_map(|w| axes[..dim].iter().map(move |a| format!("{w}_{a}")))
        .collect()
}

/// The joint order and links of a chain spec over demos with joints `have`.
pub(super) fn chain_links(
    spec: &[Vec<String>],
    have: &[String],
) -> Result<(Vec<String>, Links), ModelError> {
    let text = spec
        .iter()
        .map(|b| b.join(","))
        .collect::<Vec<_>>()
        .join("/");
    let bad = |problem: String| ModelError::BadChain {
        spec: text.clone(),
        problem,
    };
    let branches: Vec<Vec<String>> = if spec.is_empty() {
        if have.len() == SYNTH_HAND.len() && have.iter().zip(SYNTH_HAND).all(|(a, b)| a == b) {
            vec![
                SYNTH_HAND[..5].iter().map(|s| (*s).to_owned()).collect(),
                [SYNTH_HAND[0]]
                    .iter()
                    .chain(&SYNTH_HAND[5..])
                    .map(|s| (*s).to_owned())
                    .collect(),
            ]
        } else {
            vec![have.to_vec()]
        }
    } else {
        spec.to_vec()
    };
    let mut joints: Vec<String> = Vec::new();
    let mut pairs = Vec::new();
    for b in &branches {
        if b.len() < 2 {
            return Err(bad(format!(
                "branch `{}` needs at least 2 joints",
                b.join(",")
            )));
        }
        let mut prev: Option<usize> = None;
        for j in b {
            if !have.contains(j) {
                return Err(bad(format!(
                    "joint `{j}` is not in the demos (they have {})",
                    have.join(",")
                )));
            }
            let idx = match joints.iter().position(|k| k == j) {
                Some(i) => i,
                None => {
                    joints.push(j.clone());
                    joints.len() - 1
                }
            };
            if let Some(p) = prev
                && !pairs.contains(&(p, idx))
            {
                pairs.push((p, idx));
            }
            prev = Some(idx);
        }
    }
    let links = Links::new(joints.len(), &pairs).map_err(|e| bad(e.to_string()))?;
    Ok((joints, links))
}

/// The DCS settings of smallest training-only `folds`-fold error.
pub(super) fn choose_dcs(
    inputs: &[Vec<f64>],
    outputs: &[Vec<f64>],
    opts: &FitOptions,
    seed: u64,
) -> Result<(DcsConfig, Vec<CandidateScore>), ModelError> {
    let n = inputs.len();
    if opts.candidates.is_empty() {
        return Ok((opts.dcs, Vec::new()));
    }
    let folds = opts.inner_folds.min(n);
    if folds < 2 || opts.candidates.len() == 1 {
        let c = opts.candidates[0];
        return Ok((
            c.apply(&opts.dcs),
            vec![CandidateScore {
                candidate: c,
                inner_rms: f64::NAN,
            }],
        ));
    }
    // Deterministic interleaved folds of the (already shuffled or given) order.
    let mut scores = Vec::with_capacity(opts.candidates.len());
    for c in &opts.candidates {
        let cfg = c.apply(&opts.dcs);
        cfg.validate()?;
        let mut sse = 0.0;
        for f in 0..folds {
            let (mut xs, mut ys) = (Vec::new(), Vec::new());
            for i in (0..n).filter(|i| i % folds != f) {
                xs.push(inputs[i].as_slice());
                ys.push(outputs[i].as_slice());
            }
            let net = dcs::fit(&xs, &ys, &cfg, seed)?;
            for i in (0..n).filter(|i| i % folds == f) {
                sse += sq_err(&net.predict(&inputs[i])?, &outputs[i]);
            }
        }
        scores.push(CandidateScore {
            candidate: *c,
            inner_rms: (sse / n as f64).sqrt(),
        });
    }
    let best = scores.iter().enumerate().fold(0, |b, (i, s)| {
        if s.inner_rms < scores[b].inner_rms {
            i
        } else {
            b
        }
    });
    scores.swap(0, best);
    Ok((scores[0].candidate.apply(&opts.dcs), scores))
}

impl HumanModel {
    /// Fits the model: the shape model on `demos`, the constraint vectors from
    /// `constraints` (and the endpoints, see [`Endpoints`]), the DCS settings by
    /// the training-only search, the DCS on all of `demos`. Deterministic for a
    /// given `seed`.
    pub fn fit(
        demos: &DemoSet,
        constraints: Option<&ConstraintTable>,
        opts: &FitOptions,
        seed: u64,
    ) -> Result<Self, ModelError> {
        if demos.len() < 3 {
            return Err(ModelError::TooFew {
                got: demos.len(),
                need: 3,
            });
        }
        if !(2..=1000).contains(&opts.inner_folds) {
            return Err(ModelError::BadOption {
                field: "inner_folds",
                value: opts.inner_folds.to_string(),
                allowed: "2..=1000",
            });
        }
        let ShapeFit {
            kind,
            joints,
            dim,
            shape,
            training,
            ends,
            durations,
            base,
        } = fit_shape(demos, opts)?;
        let use_ends = match opts.endpoints {
            Endpoints::Auto => constraints.is_none(),
            Endpoints::Always => true,
            Endpoints::Never => false,
        };
        let mut names: Vec<String> = Vec::new();
        let ids: Vec<&str> = demos.ids();
        let table_rows = match constraints {
            Some(t) => {
                names.extend(t.names.iter().cloned());
                t.for_demos(&ids)?
            }
            None => vec![Vec::new(); ids.len()],
        };
        let mut inputs: Vec<Vec<f64>> = table_rows;
        if use_ends {
            for (n, k) in endpoint_names(dim).into_iter().zip(0..) {
                if names.contains(&n) {
                    continue;
                }
                names.push(n);
                for (row, e) in inputs.iter_mut().zip(&ends) {
                    row.push(e[k]);
                }
            }
        }
        if names.is_empty() {
            return Err(ModelError::NoConstraints);
        }
        let outputs: Vec<Vec<f64>> = training.iter().map(|t| t.coefficients.clone()).collect();
        let ranges = names
            .iter()
            .enumerate()
            .map(|(c, n)| ConstraintRange {
                name: n.clone(),
                min: inputs.iter().map(|r| r[c]).fold(f64::INFINITY, f64::min),
                max: inputs
                    .iter()
                    .map(|r| r[c])
                    .fold(f64::NEG_INFINITY, f64::max),
            })
            .collect();
        let (config, smoothing) = choose_dcs(&inputs, &outputs, opts, seed)?;
        let net = dcs::fit(&inputs, &outputs, &config, seed)?;
        tracing::info!(
            units = net.len(),
            components = shape.pca.len(),
            constraints = names.len(),
            "fitted the human model"
        );
        let training = training
            .into_iter()
            .zip(inputs)
            .map(|(t, x)| TrainingRecord {
                id: t.id,
                constraints: x,
                coefficients: t.coefficients,
            })
            .collect();
        Ok(Self {
            format_version: MODEL_FORMAT_VERSION,
            kind,
            joints,
            dim,
            shape,
            constraints: ranges,
            input_scaling: net.scaling().clone(),
            dcs: net,
            smoothing,
            training,
            duration_s: durations.iter().sum::<f64>() / durations.len() as f64,
            synthetic: opts.synthetic.clone(),
            seed,
            options: opts.clone(),
            base,
        })
    }

    /// The kind and the PCA of a shape model fitted to all of `demos` (what
    /// cross-validation reports as `components` and `explained`).
    pub fn fit_shape_only(
        demos: &DemoSet,
        opts: &FitOptions,
    ) -> Result<(DemoKind, crate::human::Pca), ModelError> {
        let f = fit_shape(demos, opts)?;
        Ok((f.kind, f.shape.pca))
    }
}

/// The shape side of a fit.
pub(super) struct ShapeFit {
    kind: DemoKind,
    joints: Vec<String>,
    dim: usize,
    shape: ShapeModel,
    training: Vec<crate::human::TrainingShape>,
    ends: Vec<Vec<f64>>,
    durations: Vec<f64>,
    base: Option<[f64; 3]>,
}

pub(super) fn fit_shape(demos: &DemoSet, opts: &FitOptions) -> Result<ShapeFit, ModelError> {
    let mut shape_opts = opts.shape;
    let mut base = None;
    let (kind, joints, dim, shape, training, ends, durations) = match demos {
        DemoSet::Points(d) => {
            let dim = d.first().map_or(3, |d| d.dim);
            let (shape, training) = ShapeModel::fit_points(d, &shape_opts)?;
            let ends: Vec<Vec<f64>> = d
                .iter()
                .map(|d| {
                    demo_endpoints(
                        &d.points[..1],
                        &d.points[d.points.len() - 1..],
                        DemoKind::Points,
                        dim,
                    )
                })
                .collect();
            let durations: Vec<f64> = d.iter().map(|d| duration(&d.t)).collect();
            (
                DemoKind::Points,
                Vec::new(),
                dim,
                shape,
                training,
                ends,
                durations,
            )
        }
        DemoSet::Chains(d) => {
            let have = d.first().map(|d| d.joints.clone()).unwrap_or_default();
            let (joints, links) = chain_links(&opts.chain, &have)?;
            let names: Vec<&str> = joints.iter().map(String::as_str).collect();
            let selected = d
                .iter()
                .map(|d| d.select(&names).map_err(ModelError::from))
                .collect::<Result<Vec<_>, _>>()?;
            if selected
                .iter()
                .all(|d| d.frames.iter().flatten().all(|p| p.z == 0.0))
            {
                shape_opts.align.rotation = RotationFreedom::AboutZ;
            }
            let (shape, training) = ShapeModel::fit_chains(&selected, &links, &shape_opts)?;
            let ends = selected
                .iter()
                .map(|d| demo_endpoints(&d.frames[0], &d.frames[d.len() - 1], DemoKind::Chain, 3))
                .collect();
            let durations = selected.iter().map(|d| duration(&d.t)).collect();
            let mean_base = selected
                .iter()
                .map(|d| d.frames[0][0])
                .sum::<Vector3<f64>>()
                / selected.len().max(1) as f64;
            base = Some([mean_base.x, mean_base.y, mean_base.z]);
            (DemoKind::Chain, joints, 3, shape, training, ends, durations)
        }
    };
    Ok(ShapeFit {
        kind,
        joints,
        dim,
        shape,
        training,
        ends,
        durations,
        base,
    })
}

/// The duration of a demo (last time minus first; 0 for one sample).
pub(super) fn duration(t: &[f64]) -> f64 {
    match (t.first(), t.last()) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    }
}
