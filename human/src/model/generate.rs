//! Generation from a fitted [`HumanModel`]: a request's constraint inputs,
//! the shape parameters (the DCS, the mean fit or the nearest demo), the
//! shape rebuilt and placed on the requested start and end.

use super::*;

impl HumanModel {
    /// Whether `start` and `end` ask a chain model for its end effector only
    /// (one point each) rather than full poses.
    pub fn is_effector_request(&self, start: &[Vector3<f64>], end: &[Vector3<f64>]) -> bool {
        self.kind == DemoKind::Chain && self.joints.len() > 1 && start.len() == 1 && end.len() == 1
    }

    /// The base position end-effector requests keep (chains), or an error
    /// asking to refit a model written before it was stored.
    pub fn base_position(&self) -> Result<Vector3<f64>, ModelError> {
        match (self.kind, self.base) {
            (DemoKind::Chain, Some([x, y, z])) if [x, y, z].iter().all(|v| v.is_finite()) => {
                Ok(Vector3::new(x, y, z))
            }
            (DemoKind::Chain, _) => Err(ModelError::BadRequest {
                problem: format!(
                    "this chain model has no stored base position (it was written by an older mimic-learner): refit it to generate from end-effector points, or give full start and end poses, one X,Y,Z per joint ({}) separated by `;`",
                    self.joints.join(";")
                ),
            }),
            (DemoKind::Points, _) => Err(ModelError::BadRequest {
                problem: "a point model has no chain base".into(),
            }),
        }
    }

    /// Chains: how far the end effector (the last joint) can be from the base
    /// with the model's mean link lengths (the sum along the path of links
    /// from the base to it).
    pub fn reach(&self) -> Option<f64> {
        let ShapeKind::Chain { links } = &self.shape.kind else {
            return None;
        };
        let mut j = links.joints().checked_sub(1)?;
        let mut total = 0.0;
        // Each joint but the base is the child of exactly one link; walk up.
        for _ in 0..links.len() {
            let Some(k) = links.pairs().iter().position(|&(_, c)| c == j) else {
                break;
            };
            total += self.shape.lengths.get(k).copied().unwrap_or(0.0);
            j = links.pairs()[k].0;
        }
        Some(total)
    }

    pub(super) fn check_ends(&self, req: &GenerateRequest) -> Result<(), ModelError> {
        let want = match self.kind {
            DemoKind::Points => 1,
            DemoKind::Chain if self.is_effector_request(&req.start, &req.end) => 1,
            DemoKind::Chain => self.joints.len(),
        };
        for (what, v) in [("start", &req.start), ("end", &req.end)] {
            if v.len() != want {
                let need = match self.kind {
                    DemoKind::Points => format!("one {}D point", self.dim),
                    DemoKind::Chain => format!(
                        "either one position per joint ({}), {} in all, for both start and end, or one end-effector ({}) position for both",
                        self.joints.join(";"),
                        self.joints.len(),
                        self.joints.last().map_or("last joint", String::as_str)
                    ),
                };
                return Err(ModelError::BadRequest {
                    problem: format!(
                        "the {what} has {} positions; this model needs {need}",
                        v.len()
                    ),
                });
            }
            if let Some(p) = v.iter().flat_map(|p| p.iter()).find(|x| !x.is_finite()) {
                return Err(ModelError::NotFinite {
                    what: what.to_owned(),
                    value: *p,
                });
            }
        }
        Ok(())
    }

    /// The constraint vector of a request, with warnings for values outside the
    /// training range.
    pub fn inputs(&self, req: &GenerateRequest) -> Result<(Vec<f64>, Vec<String>), ModelError> {
        self.check_ends(req)?;
        let known = self.constraint_names().join(",");
        if let Some(name) = req
            .constraints
            .keys()
            .find(|n| self.constraints.iter().all(|c| &c.name != *n))
        {
            return Err(ModelError::UnknownConstraint {
                name: name.clone(),
                known,
            });
        }
        let mut warnings = Vec::new();
        let ends = if self.is_effector_request(&req.start, &req.end) {
            let base = self.base_position()?;
            let reach = self.reach().unwrap_or(f64::INFINITY);
            let effector = self.joints.last().map_or("end effector", String::as_str);
            let mut ends = Vec::with_capacity(6);
            for (what, p) in [("start", req.start[0]), ("end", req.end[0])] {
                let rel = p - base;
                if rel.norm() > reach {
                    warnings.push(format!(
                        "the {what} {effector} ({}, {}, {}) is {:.4} from the base ({}, {}, {}), farther than the chain reaches ({reach:.4}): generated with the closest placement",
                        p.x,
                        p.y,
                        p.z,
                        rel.norm(),
                        base.x,
                        base.y,
                        base.z
                    ));
                }
                ends.extend(rel.iter().copied());
            }
            ends
        } else {
            demo_endpoints(&req.start, &req.end, self.kind, 3)
        };
        let mut out = Vec::with_capacity(self.constraints.len());
        for c in &self.constraints {
            let v = match (req.constraints.get(&c.name), endpoint_binding(&c.name)) {
                (Some(v), _) => *v,
                (None, Some((end, k))) if k < self.dim => ends[usize::from(end) * 3 + k],
                _ => {
                    return Err(ModelError::MissingConstraint {
                        name: c.name.clone(),
                        known,
                    });
                }
            };
            if !v.is_finite() {
                return Err(ModelError::NotFinite {
                    what: c.name.clone(),
                    value: v,
                });
            }
            if v < c.min || v > c.max {
                warnings.push(format!(
                    "{} = {v} is outside the training range [{}, {}]: the model extrapolates",
                    c.name, c.min, c.max
                ));
            }
            out.push(v);
        }
        Ok((out, warnings))
    }

    /// What generates by default: the choice of [`Selection::Guarded`], else
    /// the DCS.
    pub fn method(&self) -> Method {
        self.guard.as_ref().map_or(Method::Dcs, |g| g.method)
    }

    /// Generates a movement for `req` by the model ([`HumanModel::method`]).
    pub fn generate(&self, req: &GenerateRequest) -> Result<Generated, ModelError> {
        self.generate_with(self.method(), req)
    }

    /// Baseline: the PCA mean shape placed on the request's start and end.
    pub fn mean_fit(&self, req: &GenerateRequest) -> Result<Generated, ModelError> {
        self.generate_with(Method::MeanFit, req)
    }

    /// Baseline: the nearest training demo in (normalised) constraint space,
    /// its shape placed on the request's start and end.
    pub fn nearest(&self, req: &GenerateRequest) -> Result<Generated, ModelError> {
        self.generate_with(Method::Nearest, req)
    }

    /// The training demo nearest to constraint vector `x` in the normalised
    /// constraint space, its index and distance.
    pub fn nearest_training(&self, x: &[f64]) -> Result<(usize, f64), ModelError> {
        let xn = self.input_scaling.normalise(x);
        self.training
            .iter()
            .map(|t| sq_err(&self.input_scaling.normalise(&t.constraints), &xn))
            .enumerate()
            .fold(None, |b: Option<(usize, f64)>, (i, d)| match b {
                Some((_, bd)) if !(d < bd) => b,
                _ => Some((i, d)),
            })
            .map(|(i, d)| (i, d.sqrt()))
            .ok_or_else(|| ModelError::BadModel {
                problem: "no training records for the nearest baseline".into(),
            })
    }

    /// How far a guarded DCS is blended into the nearest demo's shape at
    /// distance `distance` from it: 0 within [`Guard::spacing`], rising
    /// smoothly to 1 at twice it.
    pub fn blend_at(&self, distance: f64) -> f64 {
        let Some(g) = &self.guard else {
            return 0.0;
        };
        if !(g.spacing > 0.0) {
            return if distance > 0.0 { 1.0 } else { 0.0 };
        }
        let u = ((distance - g.spacing) / g.spacing).clamp(0.0, 1.0);
        u * u * (3.0 - 2.0 * u)
    }

    /// The coefficients `b` for constraint vector `x` by `method`. The DCS's
    /// are padded with zeros to every PCA component and, for a guarded model,
    /// bounded (see [`Selection::Guarded`]).
    pub fn coefficients(&self, method: Method, x: &[f64]) -> Result<Vec<f64>, ModelError> {
        Ok(self.coefficients_blended(method, x)?.0)
    }

    /// [`HumanModel::coefficients`] and the blend used.
    fn coefficients_blended(
        &self,
        method: Method,
        x: &[f64],
    ) -> Result<(Vec<f64>, f64), ModelError> {
        let q = self.shape.pca.len();
        Ok(match method {
            Method::Dcs => {
                let mut b = self.dcs.predict(x)?;
                b.resize(q, 0.0);
                let Some(g) = &self.guard else {
                    return Ok((b, 0.0));
                };
                for ((v, lo), hi) in b.iter_mut().zip(&g.lower).zip(&g.upper) {
                    *v = v.clamp(*lo, *hi);
                }
                let (i, d) = self.nearest_training(x)?;
                let w = self.blend_at(d);
                if w > 0.0 {
                    let near = &self.training[i].coefficients;
                    for (v, n) in b.iter_mut().zip(near) {
                        *v = (1.0 - w) * *v + w * n;
                    }
                }
                (b, w)
            }
            Method::MeanFit => (vec![0.0; q], 0.0),
            Method::Nearest => {
                let (i, _) = self.nearest_training(x)?;
                (self.training[i].coefficients.clone(), 0.0)
            }
            Method::ShrunkNearest => {
                let w = self.guard.as_ref().map_or(1.0, |g| g.shrink);
                let (i, _) = self.nearest_training(x)?;
                (
                    self.training[i]
                        .coefficients
                        .iter()
                        .map(|b| w * b)
                        .collect(),
                    0.0,
                )
            }
        })
    }

    /// Generates by `method`: constraints → `b` → shape (eq. 3) → placed on
    /// the start and end by rotation and scale (§2.4).
    pub fn generate_with(
        &self,
        method: Method,
        req: &GenerateRequest,
    ) -> Result<Generated, ModelError> {
        let (inputs, warnings) = self.inputs(req)?;
        let (b, blend) = self.coefficients_blended(method, &inputs)?;
        let (i, distance) = self.nearest_training(&inputs)?;
        let demo = self.place(&b, &req.start, &req.end, req.samples)?;
        Ok(Generated {
            demo,
            warnings,
            inputs,
            coefficients: b,
            method,
            nearest: NearestTraining {
                demo: self.training[i].id.clone(),
                distance,
            },
            blend,
        })
    }

    /// The shape of `b` placed on `start` and `end`, at `samples` samples
    /// (chains: full poses, or end-effector points, see
    /// [`HumanModel::place_effector`]).
    pub fn place(
        &self,
        b: &[f64],
        start: &[Vector3<f64>],
        end: &[Vector3<f64>],
        samples: Option<usize>,
    ) -> Result<Trajectory, ModelError> {
        let n = self.shape.samples;
        let t: Vec<f64> = (0..n)
            .map(|i| self.duration_s * i as f64 / (n - 1) as f64)
            .collect();
        let want = samples.unwrap_or(n);
        if want < 2 {
            return Err(ModelError::BadOption {
                field: "samples",
                value: want.to_string(),
                allowed: "2 or more",
            });
        }
        let t_out: Vec<f64> = (0..want)
            .map(|i| self.duration_s * i as f64 / (want - 1) as f64)
            .collect();
        match self.shape.shape(b)? {
            Shape::Directions(d) => {
                let mut frames = if self.is_effector_request(start, end) {
                    self.place_effector(&d, &start[0], &end[0])?
                } else if self.guard.is_some() {
                    // No link may sweep more than PLACEMENT_MAX_TURN from its
                    // first direction: the paper's placement stretches a
                    // shape that turns little without limit, until its links
                    // wrap round.
                    let first = d.sample(0);
                    let turn = (1..d.samples())
                        .flat_map(|k| {
                            d.sample(k)
                                .iter()
                                .zip(first)
                                .map(|(u, v)| crate::human::angle_between(u, v))
                        })
                        .fold(0.0, f64::max);
                    let align = crate::human::AlignOptions {
                        max_scale: (turn > 0.0).then(|| (PLACEMENT_MAX_TURN / turn).max(1.0)),
                        ..self.shape.align
                    };
                    self.shape.place_chain_with(&d, start, end, &align)?
                } else {
                    self.shape.place_chain(&d, start, end)?
                };
                if want != n {
                    frames = resample_frames(&t, &frames, want)?;
                }
                Ok(Trajectory::Chain(ChainDemo {
                    id: "generated".into(),
                    joints: self.joints.clone(),
                    t: t_out,
                    frames,
                }))
            }
            Shape::Points(p) => {
                let (Some(s), Some(e)) = (start.first(), end.first()) else {
                    return Err(ModelError::BadRequest {
                        problem: "no start or end point".into(),
                    });
                };
                let mut points = self.shape.place_points(&p, s, e)?;
                if want != n {
                    points = resample_points(&t, &points, want)?;
                }
                if self.dim == 2 {
                    points.iter_mut().for_each(|p| p.z = 0.0);
                }
                Ok(Trajectory::Points(PointDemo {
                    id: "generated".into(),
                    dim: self.dim,
                    t: t_out,
                    points,
                }))
            }
        }
    }

    /// A canonical chain shape placed for end-effector points `start` and `end`:
    /// built out from the stored base ([`HumanModel::base_position`]) with the
    /// mean link lengths, then rotated about the base (and, if the model's
    /// alignment scales, scaled in arc length about the first sample as in
    /// [`Similarity::apply_directions`]) to minimise
    /// `|e₀ − start|² + |e₁ − end|²`, `e₀, e₁` the end effector at the first
    /// and last sample (a least-squares two-vector rotation for each scale,
    /// the scale searched on a log grid and refined by golden section). The
    /// base stays at the stored position in every sample. Returns the joint
    /// positions of every sample.
    pub fn place_effector(
        &self,
        canonical: &DirectionPath,
        start: &Vector3<f64>,
        end: &Vector3<f64>,
    ) -> Result<Vec<Vec<Vector3<f64>>>, ModelError> {
        let ShapeKind::Chain { links } = &self.shape.kind else {
            return Err(ModelError::BadModel {
                problem: "an end-effector placement needs a chain model".into(),
            });
        };
        let base = self.base_position()?;
        let (ps, pe) = (start - base, end - base);
        let last = links.joints() - 1;
        let ends = canonical.select_samples(&[0, canonical.samples() - 1])?;
        let lengths = &self.shape.lengths;
        let freedom = self.shape.align.rotation;
        let fit = |scale: f64| -> Result<(Rotation3<f64>, f64), ModelError> {
            let scaled = Similarity {
                angles: [0.0; 3],
                scale,
            }
            .apply_directions(&ends);
            let f = scaled.to_frames(links, Vector3::zeros(), lengths)?;
            let (e0, e1) = (f[0][last], f[1][last]);
            let r = crate::human::align::best_rotation([(e0, ps), (e1, pe)].into_iter(), freedom);
            let cost = (r * e0 - ps).norm_squared() + (r * e1 - pe).norm_squared();
            Ok((r, cost))
        };
        let scale = if self.shape.align.scale {
            // Log grid over [1/4, 4], then golden section between the best
            // point's neighbours.
            let steps = 32;
            let (lo, hi) = (0.25f64.ln(), 4.0f64.ln());
            let at = |k: usize| lo + (hi - lo) * k as f64 / steps as f64;
            let mut best = (0, f64::INFINITY);
            for k in 0..=steps {
                let c = fit(at(k).exp())?.1;
                if c < best.1 {
                    best = (k, c);
                }
            }
            let (mut a, mut b) = (at(best.0.saturating_sub(1)), at((best.0 + 1).min(steps)));
            let g = (5f64.sqrt() - 1.0) / 2.0;
            let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
            let (mut f1, mut f2) = (fit(x1.exp())?.1, fit(x2.exp())?.1);
            for _ in 0..40 {
                if f1 < f2 {
                    b = x2;
                    (x2, f2) = (x1, f1);
                    x1 = b - g * (b - a);
                    f1 = fit(x1.exp())?.1;
                } else {
                    a = x1;
                    (x1, f1) = (x2, f2);
                    x2 = a + g * (b - a);
                    f2 = fit(x2.exp())?.1;
                }
            }
            let mid = (0.5 * (a + b)).exp();
            if fit(mid)?.1 <= best.1 {
                mid
            } else {
                at(best.0).exp()
            }
        } else {
            1.0
        };
        let (r, _) = fit(scale)?;
        let r_scaled = Similarity {
            angles: [0.0; 3],
            scale,
        }
        .apply_directions(canonical);
        let placed = r_scaled.map(|_, _, u| r * u);
        Ok(placed.to_frames(links, base, lengths)?)
    }

    /// The canonical (unplaced) shape of `b` as joint or point tracks, for
    /// plots: chains built from the origin with the mean link lengths.
    pub fn canonical_tracks(&self, b: &[f64]) -> Result<Vec<Vec<Vector3<f64>>>, ModelError> {
        Ok(match (self.shape.shape(b)?, &self.shape.kind) {
            (Shape::Directions(d), ShapeKind::Chain { links }) => {
                let frames = d.to_frames(links, Vector3::zeros(), &self.shape.lengths)?;
                (0..links.joints())
                    .map(|j| frames.iter().map(|f| f[j]).collect())
                    .collect()
            }
            (Shape::Points(p), _) => vec![p],
            _ => {
                return Err(ModelError::BadModel {
                    problem: "shape and kind disagree".into(),
                });
            }
        })
    }

    /// A test demo's request: its own first and last frame (or point) and its
    /// constraints (`table` row, when the model has table constraints).
    pub fn request_for(
        &self,
        demo: &DemoRef<'_>,
        table: Option<&ConstraintTable>,
    ) -> Result<GenerateRequest, ModelError> {
        let (start, end) = match demo {
            DemoRef::Points(d) => (vec![d.points[0]], vec![d.points[d.points.len() - 1]]),
            DemoRef::Chain(d) => (d.frames[0].clone(), d.frames[d.len() - 1].clone()),
        };
        let mut constraints = BTreeMap::new();
        if let Some(t) = table {
            let id = demo.id();
            let row = t.get(id).ok_or_else(|| DemoError::MissingConstraints {
                demo: id.to_owned(),
                file: t.source.clone(),
            })?;
            for (n, v) in t.names.iter().zip(row) {
                if self.constraints.iter().any(|c| &c.name == n) {
                    constraints.insert(n.clone(), *v);
                }
            }
        }
        Ok(GenerateRequest {
            start,
            end,
            constraints,
            samples: None,
        })
    }
}
