//! Training: one online adaptation step (winner, Hebbian links, Kohonen
//! moves, the delta rule, resources, insertion), remembered units, and the
//! helpers of batch fitting.

use super::*;

impl Dcs {
    // ----- online training --------------------------------------------------

    /// One adaptation step on the sample `(x, y)` (dcs.md steps 1-7): winner and
    /// second winner, competitive Hebbian update, Kohonen adaptation, delta rule
    /// on the outputs, resources, and every [`DcsConfig::insert_every`] steps an
    /// insertion while there is room and [`Dcs::recent_error`] is above the
    /// target. The first two distinct samples of an empty network become its
    /// first two units. Remembered units ([`Dcs::insert`]) keep their centres,
    /// but the delta rule adapts their outputs like any other's.
    pub fn train_one(&mut self, x: &[f64], y: &[f64]) -> Result<(), DcsError> {
        self.check_input(x)?;
        self.check_output(y)?;
        let xn = self.scaling.normalise(x);
        self.step(&xn, y, Phase::Full, self.config.max_units);
        Ok(())
    }

    /// One training step at the normalised input (checked by the caller);
    /// growth stops at `cap` (at most `max_units`) units.
    pub(crate) fn step(&mut self, xn: &[f64], y: &[f64], phase: Phase, cap: usize) {
        self.steps += 1;
        if phase == Phase::Full {
            self.targets.push(y);
        }
        match self.units.len() {
            0 => {
                if phase == Phase::Full {
                    self.push_unit(xn, y, None);
                }
                return;
            }
            1 if phase == Phase::Full
                && self.units[0].dist2(xn).sqrt() > self.config.merge_distance =>
            {
                let r = self.push_unit(xn, y, None);
                self.set_link(0, r, 1.0);
                self.refresh_width(0);
                self.refresh_width(r);
                return;
            }
            _ => {}
        }
        let near = self.nearest(xn, 2);
        let b = near.idx[0];
        if phase == Phase::Full && near.len >= 2 {
            self.hebbian(b, near.idx[1]);
            self.adapt_centres(b, xn);
            self.refresh_widths_around(b);
        }
        let err = self.delta_rule(xn, y);
        if phase == Phase::Full {
            let keep = 1.0 - self.config.resource_decay;
            for u in &mut self.units {
                u.resource *= keep;
            }
            self.units[b].resource += err;
            // Precision loss only for absurd insert_every.
            #[allow(clippy::cast_precision_loss)]
            let a = 1.0 / self.config.insert_every as f64;
            let e2 = err * err;
            self.error_ema = Some(match self.error_ema {
                None => e2,
                Some(m) => m + a * (e2 - m),
            });
            self.since_insert += 1;
            if self.since_insert >= self.config.insert_every {
                self.since_insert = 0;
                if self.units.len() < cap.min(self.config.max_units) && self.above_target() {
                    self.insert_by_resource();
                }
            }
        }
    }

    /// Whether the running error is above [`DcsConfig::target_error`].
    pub(super) fn above_target(&self) -> bool {
        let threshold = self.config.target_error.threshold(self.targets.spread());
        self.recent_error().is_none_or(|e| e > threshold)
    }

    /// Appends a unit at the normalised `xn` with output `y`, no links.
    pub(super) fn push_unit(
        &mut self,
        xn: &[f64],
        y: &[f64],
        remembered: Option<Vec<f64>>,
    ) -> usize {
        let jacobian = match self.config.output {
            OutputMode::Constant => Vec::new(),
            OutputMode::LocalLinear => vec![0.0; self.output_dim * self.input_dim],
        };
        self.units.push(Unit {
            centre: xn.to_vec(),
            output: y.to_vec(),
            jacobian,
            width: self.lone_width(),
            resource: 0.0,
            remembered,
            links: Vec::new(),
        });
        self.units.len() - 1
    }

    pub(super) fn lone_width(&self) -> f64 {
        self.config.width_factor.max(self.config.min_width)
    }

    /// Step 2, the competitive Hebbian update: the winner's connections decay by
    /// `alpha` and are pruned below `theta` (unless that splits the graph), then
    /// `c_bs = 1`.
    pub(super) fn hebbian(&mut self, b: usize, s: usize) {
        let alpha = self.config.edge_decay;
        let theta = self.config.edge_threshold;
        let mut weak = Vec::new();
        for k in 0..self.units[b].links.len() {
            let j = self.units[b].links[k].unit;
            if j == s {
                continue;
            }
            let c = self.units[b].links[k].strength * alpha;
            self.units[b].links[k].strength = c;
            if let Some(l) = self.units[j].links.iter_mut().find(|l| l.unit == b) {
                l.strength = c;
            }
            if c < theta {
                weak.push(j);
            }
        }
        self.set_link(b, s, 1.0);
        for j in weak {
            self.remove_link(b, j);
            if !self.reachable(b, j) {
                self.set_link(b, j, theta);
            }
        }
    }

    /// Sets the connection `a`-`b` to `c` at both ends, adding it if absent.
    pub(super) fn set_link(&mut self, a: usize, b: usize, c: f64) {
        for (from, to) in [(a, b), (b, a)] {
            match self.units[from].links.iter_mut().find(|l| l.unit == to) {
                Some(l) => l.strength = c,
                None => self.units[from].links.push(Link {
                    unit: to,
                    strength: c,
                }),
            }
        }
    }

    pub(super) fn remove_link(&mut self, a: usize, b: usize) {
        self.units[a].links.retain(|l| l.unit != b);
        self.units[b].links.retain(|l| l.unit != a);
    }

    /// Whether `to` can be reached from `from` along connections.
    pub(super) fn reachable(&self, from: usize, to: usize) -> bool {
        let mut seen = vec![false; self.units.len()];
        let mut stack = vec![from];
        seen[from] = true;
        while let Some(i) = stack.pop() {
            if i == to {
                return true;
            }
            for l in &self.units[i].links {
                if !seen[l.unit] {
                    seen[l.unit] = true;
                    stack.push(l.unit);
                }
            }
        }
        false
    }

    /// Step 3, Kohonen-like adaptation of the winner and its neighbours. A
    /// remembered unit stays put; a local linear map moves its output along its
    /// Jacobian so the map itself is unchanged.
    pub(super) fn adapt_centres(&mut self, b: usize, xn: &[f64]) {
        self.move_toward(b, xn, self.config.eps_winner);
        for k in 0..self.units[b].links.len() {
            let j = self.units[b].links[k].unit;
            self.move_toward(j, xn, self.config.eps_neighbour);
        }
    }

    pub(super) fn move_toward(&mut self, i: usize, xn: &[f64], eps: f64) {
        let n = self.input_dim;
        let u = &mut self.units[i];
        if u.remembered.is_some() || eps == 0.0 {
            return;
        }
        let delta: Vec<f64> = xn
            .iter()
            .zip(&u.centre)
            .map(|(x, w)| eps * (x - w))
            .collect();
        for (w, d) in u.centre.iter_mut().zip(&delta) {
            *w += d;
        }
        if !u.jacobian.is_empty() {
            for (r, o) in u.output.iter_mut().enumerate() {
                let row = &u.jacobian[r * n..(r + 1) * n];
                *o += row.iter().zip(&delta).map(|(a, d)| a * d).sum::<f64>();
            }
        }
    }

    /// Recomputes the widths of `b`, its neighbours and theirs (every width an
    /// adaptation step around `b` can change: `b` and its neighbours move).
    pub(super) fn refresh_widths_around(&mut self, b: usize) {
        let mut touched = vec![b];
        for l in &self.units[b].links {
            touched.push(l.unit);
            touched.extend(self.units[l.unit].links.iter().map(|m| m.unit));
        }
        touched.sort_unstable();
        touched.dedup();
        for i in touched {
            self.refresh_width(i);
        }
    }

    /// `sigma_i = max(min_width, width_factor * distance to i's nearest connected
    /// unit)`; a unit without connections (only ever the single unit of a
    /// one-unit network) gets `width_factor` times the distance to the nearest
    /// other unit, or `width_factor` when alone.
    pub(super) fn refresh_width(&mut self, i: usize) {
        let u = &self.units[i];
        let mean = if u.links.is_empty() {
            let nearest = self
                .units
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, v)| v.dist2(&u.centre))
                .fold(f64::INFINITY, f64::min);
            if nearest.is_finite() {
                nearest.sqrt()
            } else {
                1.0
            }
        } else {
            u.links
                .iter()
                .map(|l| self.units[l.unit].dist2(&u.centre).sqrt())
                .fold(f64::INFINITY, f64::min)
        };
        let w = (self.config.width_factor * mean).max(self.config.min_width);
        self.units[i].width = w;
    }

    /// Step 7, the delta rule on the outputs (and Jacobians) of the support;
    /// returns `||y - F(x)||` before the update.
    pub(super) fn delta_rule(&mut self, xn: &[f64], y: &[f64]) -> f64 {
        let mut f = vec![0.0; self.output_dim];
        let mut support = Vec::new();
        self.blend(xn, &mut f, |i, g| support.push((i, g)));
        let e: Vec<f64> = y.iter().zip(&f).map(|(a, b)| a - b).collect();
        let err = e.iter().map(|v| v * v).sum::<f64>().sqrt();
        let eta = self.config.learning_rate;
        let eta_a = self.config.jacobian_rate;
        let n = self.input_dim;
        for (i, g) in support {
            let u = &mut self.units[i];
            for (o, ev) in u.output.iter_mut().zip(&e) {
                *o += eta * g * ev;
            }
            if !u.jacobian.is_empty() && eta_a > 0.0 {
                // Normalised by sigma²: the change of A_i (x - w_i) at a
                // displacement of one width is about eta_a g e, like the
                // output's eta g e, whatever the unit's size.
                let scale = eta_a * g / (u.width * u.width);
                for (r, ev) in e.iter().enumerate() {
                    let row = &mut u.jacobian[r * n..(r + 1) * n];
                    for (a, (x, w)) in row.iter_mut().zip(xn.iter().zip(&u.centre)) {
                        *a += scale * ev * (x - w);
                    }
                }
            }
        }
        err
    }

    /// Step 5: a unit between the unit of largest resource `q` and its neighbour
    /// of largest resource `f`, at the resource-weighted mean (see
    /// [`DcsConfig::insert_fraction_min`]); output, Jacobian and resource
    /// interpolated alike; the connection `q`-`f` replaced by `q`-`r`-`f`.
    pub(super) fn insert_by_resource(&mut self) {
        let Some(q) = argmax(self.units.iter().map(|u| u.resource)) else {
            return;
        };
        let Some(f) = self.units[q].links.iter().map(|l| l.unit).max_by(|&a, &b| {
            self.units[a]
                .resource
                .total_cmp(&self.units[b].resource)
                .then(b.cmp(&a))
        }) else {
            return;
        };
        let (tq, tf) = (self.units[q].resource, self.units[f].resource);
        let g = if tq + tf > 0.0 { tf / (tq + tf) } else { 0.5 };
        let g = g.clamp(self.config.insert_fraction_min, 0.5);
        let lerp = |a: &[f64], b: &[f64]| -> Vec<f64> {
            a.iter().zip(b).map(|(x, y)| x + g * (y - x)).collect()
        };
        let (uq, uf) = (&self.units[q], &self.units[f]);
        let centre = lerp(&uq.centre, &uf.centre);
        let output = lerp(&uq.output, &uf.output);
        let jacobian = lerp(&uq.jacobian, &uf.jacobian);
        let split = self.config.resource_split;
        let (tq, tf) = (tq * split, tf * split);
        self.units[q].resource = tq;
        self.units[f].resource = tf;
        self.units.push(Unit {
            centre,
            output,
            jacobian,
            width: self.lone_width(),
            resource: tq + g * (tf - tq),
            remembered: None,
            links: Vec::new(),
        });
        let r = self.units.len() - 1;
        self.remove_link(q, f);
        self.set_link(q, r, 1.0);
        self.set_link(r, f, 1.0);
        for i in [q, f, r] {
            self.refresh_width(i);
        }
    }

    /// Adds a unit at the sample `(x, y)` and makes the network reproduce it:
    /// what the transfer learner does when it has solved a new constraint.
    ///
    /// The unit is connected to its two nearest units (strength 1), its centre
    /// never moves in later training, and it remembers `y`
    /// ([`Unit::remembered`]). In [`OutputMode::LocalLinear`] the Jacobians of
    /// the new unit and of its neighbours are re-estimated by ridge least squares
    /// from their neighbours' values ([`DcsConfig::jacobian_ridge`]). Then the
    /// outputs of all remembered units are solved jointly (ridge least squares)
    /// so that the network's output at every
    /// remembered centre is its remembered output ([`DcsConfig::recall_ridge`]):
    /// eq. 5 blends neighbours, and a unit whose output were just `y` would be
    /// pulled toward them. The solved outputs may therefore lie somewhat outside
    /// the range of the remembered ones (what the blend needs). A sample
    /// within [`DcsConfig::merge_distance`] of a unit updates that unit instead.
    /// Costs one solve of a system of the number of remembered units.
    pub fn insert(&mut self, x: &[f64], y: &[f64]) -> Result<Inserted, DcsError> {
        self.check_input(x)?;
        self.check_output(y)?;
        let xn = self.scaling.normalise(x);
        self.targets.push(y);
        if !self.units.is_empty() {
            let near = self.nearest(&xn, 1);
            let b = near.idx[0];
            if near.d2[0].sqrt() <= self.config.merge_distance {
                self.units[b].remembered = Some(y.to_vec());
                self.units[b].output = y.to_vec();
                if self.config.output == OutputMode::LocalLinear {
                    self.estimate_jacobians_around(b);
                }
                self.solve_remembered();
                return Ok(Inserted::Updated(b));
            }
        }
        if self.units.len() >= self.config.max_units {
            return Err(DcsError::Full {
                max_units: self.config.max_units,
            });
        }
        let near = self.nearest(&xn, 2);
        let others = near.len;
        let r = self.push_unit(&xn, y, Some(y.to_vec()));
        for &j in &near.idx[..others] {
            self.set_link(r, j, 1.0);
        }
        self.refresh_widths_around(r);
        if self.config.output == OutputMode::LocalLinear {
            self.estimate_jacobians_around(r);
        }
        self.solve_remembered();
        Ok(Inserted::Added(r))
    }

    pub(super) fn estimate_jacobians_around(&mut self, r: usize) {
        let mut around: Vec<usize> = self.units[r].links.iter().map(|l| l.unit).collect();
        around.insert(0, r);
        for i in around {
            self.estimate_jacobian(i);
        }
    }

    /// The value a unit should have at its centre: its remembered output, or its
    /// output.
    pub(super) fn anchor_value(&self, i: usize) -> &[f64] {
        let u = &self.units[i];
        u.remembered.as_deref().unwrap_or(&u.output)
    }

    /// `A_i` by ridge least squares: `value_j - value_i ≈ A_i (w_j - w_i)` over
    /// the neighbours `j`.
    pub(super) fn estimate_jacobian(&mut self, i: usize) {
        let (n, m) = (self.input_dim, self.output_dim);
        let u = &self.units[i];
        let k = u.links.len();
        if k == 0 {
            return;
        }
        let vi = self.anchor_value(i);
        let d = DMatrix::from_fn(k, n, |row, col| {
            self.units[u.links[row].unit].centre[col] - u.centre[col]
        });
        let t = DMatrix::from_fn(k, m, |row, col| {
            self.anchor_value(u.links[row].unit)[col] - vi[col]
        });
        let mut normal = d.transpose() * &d;
        // n is small; the ridge is relative to the mean squared extent.
        #[allow(clippy::cast_precision_loss)]
        let ridge = (self.config.jacobian_ridge * normal.trace() / n as f64).max(1e-300);
        for j in 0..n {
            normal[(j, j)] += ridge;
        }
        let Some(chol) = normal.cholesky() else {
            return;
        };
        let x = chol.solve(&(d.transpose() * t)); // n × m
        if x.iter().all(|v| v.is_finite()) {
            let jac = &mut self.units[i].jacobian;
            for r in 0..m {
                for c in 0..n {
                    jac[r * n + c] = x[(c, r)];
                }
            }
        }
    }

    /// Solves the outputs of the remembered units so the network reproduces
    /// each remembered output at its centre (see [`Dcs::insert`]).
    pub(super) fn solve_remembered(&mut self) {
        let anchors: Vec<usize> = (0..self.units.len())
            .filter(|&i| self.units[i].remembered.is_some())
            .collect();
        let p = anchors.len();
        if p == 0 || p > MAX_SOLVE_UNKNOWNS {
            return;
        }
        let m = self.output_dim;
        let mut pos = vec![usize::MAX; self.units.len()];
        for (k, &a) in anchors.iter().enumerate() {
            pos[a] = k;
        }
        let mut g = DMatrix::<f64>::zeros(p, p);
        let mut rhs = DMatrix::<f64>::zeros(p, m);
        let mut targets = DMatrix::<f64>::zeros(p, m);
        let mut out = vec![0.0; m];
        let mut part = vec![0.0; m];
        for (row, &k) in anchors.iter().enumerate() {
            let xk = self.units[k].centre.clone();
            let t = self.anchor_value(k);
            for c in 0..m {
                targets[(row, c)] = t[c];
                rhs[(row, c)] = t[c];
            }
            let mut support = Vec::new();
            self.blend(&xk, &mut out, |i, w| support.push((i, w)));
            for (i, w) in support {
                // The unit's value at xk, minus its output if that is unknown.
                part.fill(0.0);
                self.units[i].add_value(&xk, w, &mut part);
                if pos[i] != usize::MAX {
                    g[(row, pos[i])] += w;
                    for (pv, o) in part.iter_mut().zip(&self.units[i].output) {
                        *pv -= w * o;
                    }
                }
                for (c, pv) in part.iter().enumerate() {
                    rhs[(row, c)] -= pv;
                }
            }
        }
        let mut normal = g.transpose() * &g;
        // p <= max_units.
        #[allow(clippy::cast_precision_loss)]
        let mean_diag = normal.trace() / p as f64;
        let mu = (self.config.recall_ridge * mean_diag).max(1e-300);
        for j in 0..p {
            normal[(j, j)] += mu;
        }
        let Some(chol) = normal.cholesky() else {
            return;
        };
        let sol = chol.solve(&(g.transpose() * rhs + targets * mu));
        if !sol.iter().all(|v| v.is_finite()) {
            return;
        }
        for (row, &k) in anchors.iter().enumerate() {
            for c in 0..m {
                self.units[k].output[c] = sol[(row, c)];
            }
        }
    }

    // ----- batch helpers ----------------------------------------------------

    /// `sum ||y - F(x)||²` over normalised samples.
    pub(crate) fn sum_squared_error(&self, xs: &[Vec<f64>], ys: &[Vec<f64>]) -> f64 {
        let mut f = vec![0.0; self.output_dim];
        let mut total = 0.0;
        for (x, y) in xs.iter().zip(ys) {
            self.blend(x, &mut f, |_, _| {});
            total += y
                .iter()
                .zip(&f)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>();
        }
        total
    }

    /// Solves the output layer (outputs, and Jacobians for local linear maps) by
    /// ridge least squares over the normalised samples; centres, widths and
    /// graph unchanged. Returns false (network unchanged) if the solve fails.
    pub(crate) fn solve_outputs(&mut self, xs: &[Vec<f64>], ys: &[Vec<f64>]) -> bool {
        let (n, m) = (self.input_dim, self.output_dim);
        let per = if self.config.output == OutputMode::LocalLinear {
            1 + n
        } else {
            1
        };
        let params = self.units.len() * per;
        if params > MAX_SOLVE_UNKNOWNS {
            return false;
        }
        let mut normal = DMatrix::<f64>::zeros(params, params);
        let mut rhs = DMatrix::<f64>::zeros(params, m);
        let mut out = vec![0.0; m];
        let mut row: Vec<(usize, f64)> = Vec::new();
        for (x, y) in xs.iter().zip(ys) {
            row.clear();
            let mut support = Vec::new();
            self.blend(x, &mut out, |i, w| support.push((i, w)));
            for (i, w) in support {
                row.push((i * per, w));
                if per > 1 {
                    let c = &self.units[i].centre;
                    for d in 0..n {
                        row.push((i * per + 1 + d, w * (x[d] - c[d])));
                    }
                }
            }
            for &(a, va) in &row {
                for &(b, vb) in &row {
                    normal[(a, b)] += va * vb;
                }
                for c in 0..m {
                    rhs[(a, c)] += va * y[c];
                }
            }
        }
        // params <= max_units * (1 + n).
        #[allow(clippy::cast_precision_loss)]
        let mean_diag = normal.trace() / params as f64;
        let mu = (self.config.output_ridge * mean_diag).max(1e-300);
        for j in 0..params {
            normal[(j, j)] += mu;
        }
        // Units no sample reaches keep their values: the ridge pulls toward them.
        for (i, u) in self.units.iter().enumerate() {
            for c in 0..m {
                rhs[(i * per, c)] += mu * u.output[c];
                for d in 0..per - 1 {
                    rhs[(i * per + 1 + d, c)] += mu * u.jacobian[c * n + d];
                }
            }
        }
        let Some(chol) = normal.cholesky() else {
            return false;
        };
        let sol = chol.solve(&rhs);
        if !sol.iter().all(|v| v.is_finite()) {
            return false;
        }
        for (i, u) in self.units.iter_mut().enumerate() {
            for c in 0..m {
                u.output[c] = sol[(i * per, c)];
                for d in 0..per - 1 {
                    u.jacobian[c * n + d] = sol[(i * per + 1 + d, c)];
                }
            }
        }
        true
    }
}

/// Index of the largest value (the first of equals); `None` when empty.
fn argmax(values: impl Iterator<Item = f64>) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, v) in values.enumerate() {
        if best.is_none_or(|(_, b)| v > b) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}
