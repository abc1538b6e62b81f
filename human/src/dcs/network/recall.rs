//! Recall: the network's output at an input (paper eq. 5), the normalised
//! RBF blend of the nearest units' local models.

use super::*;

impl Dcs {
    // ----- prediction -------------------------------------------------------

    pub(super) fn check_input(&self, x: &[f64]) -> Result<(), DcsError> {
        check_vector(x, self.input_dim, &|| "input".to_string())
    }

    pub(super) fn check_output(&self, y: &[f64]) -> Result<(), DcsError> {
        check_vector(y, self.output_dim, &|| "output".to_string())
    }

    /// Runs `f` on the normalised `x`, on the stack when it is small.
    pub(super) fn with_normalised<R>(&self, x: &[f64], f: impl FnOnce(&[f64]) -> R) -> R {
        if self.input_dim <= STACK_DIM {
            let mut buf = [0.0; STACK_DIM];
            for (d, (b, v)) in buf.iter_mut().zip(x).enumerate() {
                *b = self.scaling.normalise_dim(d, *v);
            }
            f(&buf[..self.input_dim])
        } else {
            f(&self.scaling.normalise(x))
        }
    }

    /// The `k` (at most [`MAX_NEAREST`]) units nearest to `xn`, nearest first;
    /// ties go to the lower index.
    pub(super) fn nearest(&self, xn: &[f64], k: usize) -> Nearest {
        let k = k.clamp(1, MAX_NEAREST);
        let mut n = Nearest {
            idx: [0; MAX_NEAREST],
            d2: [f64::INFINITY; MAX_NEAREST],
            len: 0,
        };
        for (i, u) in self.units.iter().enumerate() {
            let d = u.dist2(xn);
            if n.len == k && d >= n.d2[k - 1] {
                continue;
            }
            let mut pos = n.len.min(k - 1);
            if n.len < k {
                n.len += 1;
            }
            while pos > 0 && d < n.d2[pos - 1] {
                n.idx[pos] = n.idx[pos - 1];
                n.d2[pos] = n.d2[pos - 1];
                pos -= 1;
            }
            n.idx[pos] = i;
            n.d2[pos] = d;
        }
        n
    }

    /// Calls `f` for every unit of the support of the input whose nearest units
    /// are `near` (eq. 5's `A_p(x)` or the `k` nearest), the winner first.
    #[inline]
    pub(super) fn for_support(&self, near: &Nearest, mut f: impl FnMut(usize)) {
        match self.config.support {
            Support::WinnerAndNeighbours => {
                let b = near.idx[0];
                f(b);
                for l in &self.units[b].links {
                    f(l.unit);
                }
            }
            Support::Nearest { .. } => {
                for &i in &near.idx[..near.len] {
                    f(i);
                }
            }
        }
    }

    pub(super) fn support_k(&self) -> usize {
        match self.config.support {
            Support::WinnerAndNeighbours => 1,
            Support::Nearest { k } => k,
        }
    }

    /// Eq. 5 at the normalised input `xn` (the network must not be empty): writes
    /// the output into `out` and calls `visit(unit, weight)` for every unit of
    /// the support. Returns the nearest units.
    ///
    /// The Gaussians `h_i = exp(-||xn - w_i||² / (2 sigma_i²))` are scaled by
    /// `exp(z_min)` (`z_min` the smallest exponent) before normalising, which
    /// cancels in the ratio and keeps the sum from underflowing far from every
    /// unit: there the output tends to that of the unit with the smallest
    /// `distance / width`, never 0/0.
    pub(super) fn blend(
        &self,
        xn: &[f64],
        out: &mut [f64],
        mut visit: impl FnMut(usize, f64),
    ) -> Nearest {
        let near = self.nearest(xn, self.support_k());
        let z = |i: usize| {
            let u = &self.units[i];
            u.dist2(xn) / (2.0 * u.width * u.width)
        };
        let mut z_min = f64::INFINITY;
        self.for_support(&near, |i| z_min = z_min.min(z(i)));
        let mut sum = 0.0;
        self.for_support(&near, |i| sum += (z_min - z(i)).exp());
        out.fill(0.0);
        // sum >= 1: the term with z = z_min contributes exactly 1.
        self.for_support(&near, |i| {
            let g = (z_min - z(i)).exp() / sum;
            self.units[i].add_value(xn, g, out);
            visit(i, g);
        });
        near
    }

    /// The network's output for `x` (eq. 5). Work is bounded by the number of
    /// units times the input and output dimensions.
    pub fn predict(&self, x: &[f64]) -> Result<Vec<f64>, DcsError> {
        let mut out = vec![0.0; self.output_dim];
        self.predict_into(x, &mut out)?;
        Ok(out)
    }

    /// [`Dcs::predict`] into a caller's buffer of [`Dcs::output_dim`] values;
    /// allocates nothing for inputs of up to 64 dimensions.
    pub fn predict_into(&self, x: &[f64], out: &mut [f64]) -> Result<(), DcsError> {
        self.check_input(x)?;
        if out.len() != self.output_dim {
            return Err(DcsError::DimensionMismatch {
                what: "output buffer".into(),
                expected: self.output_dim,
                got: out.len(),
            });
        }
        if self.units.is_empty() {
            return Err(DcsError::Empty);
        }
        self.with_normalised(x, |xn| {
            self.blend(xn, out, |_, _| {});
        });
        Ok(())
    }

    /// The output with the units that made it and the distance to the winner
    /// (normalised units), so a caller can tell an input outside the training
    /// range ([`Prediction::distance_in_widths`]).
    pub fn predict_with_support(&self, x: &[f64]) -> Result<Prediction, DcsError> {
        self.check_input(x)?;
        if self.units.is_empty() {
            return Err(DcsError::Empty);
        }
        let mut output = vec![0.0; self.output_dim];
        let mut support = Vec::new();
        let near = self.with_normalised(x, |xn| {
            self.blend(xn, &mut output, |unit, weight| {
                support.push(Contribution { unit, weight });
            })
        });
        let winner = near.idx[0];
        Ok(Prediction {
            output,
            support,
            winner,
            winner_distance: near.d2[0].sqrt(),
            winner_width: self.units[winner].width,
        })
    }
}
