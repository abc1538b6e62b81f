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
                inner_rms: None,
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
            inner_rms: Some((sse / n as f64).sqrt()),
        });
    }
    let best = scores.iter().enumerate().fold(0, |b, (i, s)| {
        if s.inner_rms.unwrap_or(f64::INFINITY) < scores[b].inner_rms.unwrap_or(f64::INFINITY) {
            i
        } else {
            b
        }
    });
    scores.swap(0, best);
    Ok((scores[0].candidate.apply(&opts.dcs), scores))
}

/// The paper's DCS candidates of `grid`: constant outputs over the winner and
/// its neighbours (eq. 5); the default grid's when `grid` has none.
pub(super) fn paper_candidates(grid: &[Candidate]) -> Vec<Candidate> {
    let paper = |c: &&Candidate| {
        c.output == OutputMode::Constant && c.support == Support::WinnerAndNeighbours
    };
    let mine: Vec<Candidate> = grid.iter().filter(paper).copied().collect();
    if mine.is_empty() {
        Candidate::default_grid()
            .iter()
            .filter(paper)
            .copied()
            .collect()
    } else {
        mine
    }
}

/// The joints along which [`body::BodyOptions`] measures a chain's length:
/// the first branch of the chain spec, or all the demos' joints.
pub(super) fn body_chain(opts: &FitOptions, set: &DemoSet) -> Vec<String> {
    match (opts.chain.first(), set) {
        (Some(b), _) => b.clone(),
        (None, DemoSet::Chains(d)) => d.first().map(|d| d.joints.clone()).unwrap_or_default(),
        (None, DemoSet::Points(_)) => Vec::new(),
    }
}

/// The demos of `set` at `idx`, in that order.
pub(super) fn subset(set: &DemoSet, idx: &[usize]) -> DemoSet {
    match set {
        DemoSet::Points(d) => DemoSet::Points(idx.iter().map(|&i| d[i].clone()).collect()),
        DemoSet::Chains(d) => DemoSet::Chains(idx.iter().map(|&i| d[i].clone()).collect()),
    }
}

/// A fit up to the DCS: the shape model and the constraint vectors.
pub(super) struct Prepared {
    pub(super) shape: ShapeFit,
    pub(super) names: Vec<String>,
    pub(super) inputs: Vec<Vec<f64>>,
    pub(super) outputs: Vec<Vec<f64>>,
}

/// Checks the options and the number of demos, fits the shape model and builds
/// the constraint vectors.
pub(super) fn prepare(
    demos: &DemoSet,
    constraints: Option<&ConstraintTable>,
    opts: &FitOptions,
) -> Result<Prepared, ModelError> {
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
    let shape = fit_shape(demos, opts)?;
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
        for (n, k) in endpoint_names(shape.dim).into_iter().zip(0..) {
            if names.contains(&n) {
                continue;
            }
            names.push(n);
            for (row, e) in inputs.iter_mut().zip(&shape.ends) {
                row.push(e[k]);
            }
        }
    }
    if names.is_empty() {
        return Err(ModelError::NoConstraints);
    }
    let outputs = shape
        .training
        .iter()
        .map(|t| t.coefficients.clone())
        .collect();
    Ok(Prepared {
        shape,
        names,
        inputs,
        outputs,
    })
}

impl Prepared {
    /// The model with a DCS of `config` fitted to the first `components`
    /// coefficients (no guard).
    pub(super) fn assemble(
        &self,
        config: &DcsConfig,
        smoothing: Vec<CandidateScore>,
        components: usize,
        opts: &FitOptions,
        seed: u64,
    ) -> Result<HumanModel, ModelError> {
        let q = components.min(self.shape.shape.pca.len());
        let outputs: Vec<&[f64]> = self.outputs.iter().map(|b| &b[..q]).collect();
        let net = dcs::fit(&self.inputs, &outputs, config, seed)?;
        let ranges = self
            .names
            .iter()
            .enumerate()
            .map(|(c, n)| ConstraintRange {
                name: n.clone(),
                min: self
                    .inputs
                    .iter()
                    .map(|r| r[c])
                    .fold(f64::INFINITY, f64::min),
                max: self
                    .inputs
                    .iter()
                    .map(|r| r[c])
                    .fold(f64::NEG_INFINITY, f64::max),
            })
            .collect();
        let s = &self.shape;
        let training = s
            .training
            .iter()
            .zip(&self.inputs)
            .map(|(t, x)| TrainingRecord {
                id: t.id.clone(),
                constraints: x.clone(),
                coefficients: t.coefficients.clone(),
            })
            .collect();
        Ok(HumanModel {
            format_version: MODEL_FORMAT_VERSION,
            kind: s.kind,
            joints: s.joints.clone(),
            dim: s.dim,
            shape: s.shape.clone(),
            constraints: ranges,
            input_scaling: net.scaling().clone(),
            dcs: net,
            smoothing,
            training,
            duration_s: s.durations.iter().sum::<f64>() / s.durations.len() as f64,
            synthetic: opts.synthetic.clone(),
            seed,
            options: opts.clone(),
            base: s.base,
            guard: None,
        })
    }
}

impl HumanModel {
    /// Fits the model: the shape model on `demos`, the constraint vectors from
    /// `constraints` (and the endpoints, see [`Endpoints`]), then by
    /// [`FitOptions::selection`] the DCS settings (and, guarded, what
    /// generates) on the training demos alone, the DCS on all of `demos`.
    /// Deterministic for a given `seed`.
    pub fn fit(
        demos: &DemoSet,
        constraints: Option<&ConstraintTable>,
        opts: &FitOptions,
        seed: u64,
    ) -> Result<Self, ModelError> {
        let normalised;
        let demos = match &opts.body {
            Some(body) => {
                normalised = body.normalise_set(demos, &body_chain(opts, demos))?;
                &normalised
            }
            None => demos,
        };
        let prepared = prepare(demos, constraints, opts)?;
        let q = prepared.shape.shape.pca.len();
        let model = match opts.selection {
            Selection::Paper | Selection::Search => {
                let mut o = opts.clone();
                if opts.selection == Selection::Paper {
                    o.candidates = paper_candidates(&opts.candidates);
                }
                let (config, smoothing) =
                    choose_dcs(&prepared.inputs, &prepared.outputs, &o, seed)?;
                prepared.assemble(&config, smoothing, q, opts, seed)?
            }
            Selection::Guarded => {
                super::select::fit_guarded(demos, constraints, &prepared, opts, seed)?
            }
        };
        tracing::info!(
            units = model.dcs.len(),
            components = q,
            constraints = model.constraints.len(),
            method = ?model.method(),
            "fitted the human model"
        );
        Ok(model)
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
    pub(super) kind: DemoKind,
    pub(super) joints: Vec<String>,
    pub(super) dim: usize,
    pub(super) shape: ShapeModel,
    pub(super) training: Vec<crate::human::TrainingShape>,
    pub(super) ends: Vec<Vec<f64>>,
    pub(super) durations: Vec<f64>,
    pub(super) base: Option<[f64; 3]>,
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
