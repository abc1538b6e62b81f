//! Per-dimension input normalisation, stored with the network.

use serde::{Deserialize, Serialize};

use super::config::DcsError;

/// The affine map from an input `x` to the normalised input the network works in:
/// `x̃_d = (x_d - offset_d) / scale_d`.
///
/// [`InputScaling::fit`] maps the training inputs' range in every dimension onto
/// [0, 1], so that distances weigh all constraints alike (dcs.md: "normalise
/// inputs to comparable ranges"); a dimension with no spread keeps scale 1.
/// Online networks take a given scaling ([`Dcs::new_online_scaled`](super::Dcs::new_online_scaled)),
/// e.g. the known range of each constraint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ScalingUnchecked")]
pub struct InputScaling {
    offset: Vec<f64>,
    scale: Vec<f64>,
}

/// The serialised fields, before validation.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScalingUnchecked {
    offset: Vec<f64>,
    scale: Vec<f64>,
}

impl TryFrom<ScalingUnchecked> for InputScaling {
    type Error = DcsError;

    fn try_from(u: ScalingUnchecked) -> Result<Self, DcsError> {
        InputScaling::new(u.offset, u.scale)
    }
}

impl InputScaling {
    /// The identity on `dim` dimensions (offset 0, scale 1).
    pub fn identity(dim: usize) -> Self {
        Self {
            offset: vec![0.0; dim],
            scale: vec![1.0; dim],
        }
    }

    /// A given scaling; offsets must be finite, scales finite and positive, both
    /// of the same length.
    pub fn new(offset: Vec<f64>, scale: Vec<f64>) -> Result<Self, DcsError> {
        if offset.len() != scale.len() {
            return Err(DcsError::DimensionMismatch {
                what: "scale".into(),
                expected: offset.len(),
                got: scale.len(),
            });
        }
        let s = Self { offset, scale };
        s.validate()?;
        Ok(s)
    }

    /// Maps the range `[min_d, max_d]` of each dimension onto [0, 1]: offset `min_d`,
    /// scale `max_d - min_d` (1 where the range is empty or below 1e-12 of the
    /// magnitude). The inputs must be non-empty, of equal length and finite (the
    /// callers check).
    pub fn fit<I: AsRef<[f64]>>(inputs: &[I]) -> Self {
        let dim = inputs.first().map_or(0, |x| x.as_ref().len());
        let mut lo = vec![f64::INFINITY; dim];
        let mut hi = vec![f64::NEG_INFINITY; dim];
        for x in inputs {
            for ((l, h), v) in lo.iter_mut().zip(hi.iter_mut()).zip(x.as_ref()) {
                *l = l.min(*v);
                *h = h.max(*v);
            }
        }
        let scale = lo
            .iter()
            .zip(&hi)
            .map(|(l, h)| {
                let range = h - l;
                if range > 1e-12 * l.abs().max(h.abs()) && range.is_finite() && range > 0.0 {
                    range
                } else {
                    1.0
                }
            })
            .collect();
        let offset = lo
            .into_iter()
            .map(|l| if l.is_finite() { l } else { 0.0 })
            .collect();
        Self { offset, scale }
    }

    /// Number of input dimensions.
    pub fn dim(&self) -> usize {
        self.offset.len()
    }

    /// The offsets (subtracted first).
    pub fn offset(&self) -> &[f64] {
        &self.offset
    }

    /// The scales (divided by next).
    pub fn scale(&self) -> &[f64] {
        &self.scale
    }

    /// The normalised value of component `d < dim()`.
    #[inline]
    pub(crate) fn normalise_dim(&self, d: usize, value: f64) -> f64 {
        (value - self.offset[d]) / self.scale[d]
    }

    /// The normalised input `x̃` (`x` should have [`InputScaling::dim`]
    /// components; extra ones are dropped).
    pub fn normalise(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(self.offset.iter().zip(&self.scale))
            .map(|(v, (o, s))| (v - o) / s)
            .collect()
    }

    /// The input whose normalised value is `xn` (extra components are
    /// dropped).
    pub fn denormalise(&self, xn: &[f64]) -> Vec<f64> {
        xn.iter()
            .zip(self.offset.iter().zip(&self.scale))
            .map(|(v, (o, s))| v * s + o)
            .collect()
    }

    pub(crate) fn validate(&self) -> Result<(), DcsError> {
        if self.offset.len() != self.scale.len() {
            return Err(DcsError::DimensionMismatch {
                what: "scale".into(),
                expected: self.offset.len(),
                got: self.scale.len(),
            });
        }
        for (dim, &value) in self.offset.iter().enumerate() {
            if !value.is_finite() {
                return Err(DcsError::BadScaling {
                    field: "offset",
                    dim,
                    value,
                });
            }
        }
        for (dim, &value) in self.scale.iter().enumerate() {
            if !(value.is_finite() && value > 0.0) {
                return Err(DcsError::BadScaling {
                    field: "scale",
                    dim,
                    value,
                });
            }
        }
        Ok(())
    }
}
