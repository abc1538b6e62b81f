//! Segmentation of continuous recordings into single movements, at minima of the
//! speed of one tracked point (for an arm, the wrist).
//!
//! # Method
//! 1. **Speed.** The tracked positions are smoothed with a Gaussian kernel in time
//!    (σ = [`SegmentOptions::smooth_s`], truncated at 3σ, renormalised at the
//!    ends); the speed is the norm of the central difference of the smoothed
//!    positions (one-sided at the ends), in the data's unit per second.
//! 2. **Rest cuts.** Every run of frames slower than
//!    [`SegmentOptions::rest_speed`] that does not touch the start or end of the
//!    recording is cut once, at its slowest frame ([`Boundary::Rest`]).
//! 3. **Dip cuts.** Between rest cuts, every local minimum of the speed is a
//!    candidate cut. Its *dip ratio* is its speed over the lower of the two speed
//!    peaks on either side (up to the neighbouring cuts). The candidate with the
//!    largest ratio is dropped while that ratio exceeds
//!    [`SegmentOptions::max_dip_ratio`], the peaks recomputed each time; the
//!    survivors are cuts ([`Boundary::Dip`]). This separates two reaches that
//!    follow each other without a pause, but not the wobbles of one reach.
//! 4. **Trimming.** Each piece between consecutive cuts loses its leading and
//!    trailing rest frames, keeping one rest frame at each end, so that a
//!    movement starts and ends where the hand begins and stops moving.
//! 5. **Verdict.** A piece whose peak speed is below
//!    [`SegmentOptions::min_peak_speed`] is dropped as [`Verdict::TooSlow`]
//!    (tracker jitter, fiddling); one shorter than
//!    [`SegmentOptions::min_duration_s`] as [`Verdict::TooShort`]; the others are
//!    kept, numbered from 1 in each recording, as demos `<clip>#<k>`.
//!
//! The defaults suit a wrist tracked in metres at tens of frames per second: on
//! the real reaches of `data/human-arm/` (at an assumed 30 frames/s) the
//! smoothed wrist speed has median 0.02 m/s and 90th percentile 0.10 m/s, and
//! reaches peak at 0.15-0.5 m/s. Data in other units need other speeds.
//! Every piece, kept or not, is listed in the [`SegmentReport`] with its frames,
//! boundaries and verdict.

use super::{ChainDemo, DemoError, DemoSet, PointDemo};
use nalgebra::Vector3;
use std::fmt;

/// The thresholds of segmentation (see the [module documentation](self)).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SegmentOptions {
    /// σ of the Gaussian smoothing of positions, seconds, in [0, 10]; 0 = none.
    /// Default 0.1 s.
    pub smooth_s: f64,
    /// Speed below which the point is at rest, data unit per second, ≥ 0.
    /// Default 0.03 (m/s).
    pub rest_speed: f64,
    /// Least peak speed of a kept movement, ≥ `rest_speed`. Default 0.15 (m/s).
    pub min_peak_speed: f64,
    /// Least duration of a kept movement (after trimming), seconds, ≥ 0.
    /// Default 0.4 s.
    pub min_duration_s: f64,
    /// Largest dip ratio (speed at the minimum over the lower neighbouring peak)
    /// at which a minimum above rest speed still cuts, in (0, 1]. Default 0.5.
    pub max_dip_ratio: f64,
}

impl Default for SegmentOptions {
    fn default() -> Self {
        Self {
            smooth_s: 0.1,
            rest_speed: 0.03,
            min_peak_speed: 0.15,
            min_duration_s: 0.4,
            max_dip_ratio: 0.5,
        }
    }
}

impl SegmentOptions {
    /// Checks every threshold against the range documented on its field.
    pub fn validate(&self) -> Result<(), DemoError> {
        let check = |field, value: f64, ok: bool, allowed| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(DemoError::BadOption {
                    field,
                    value,
                    allowed,
                })
            }
        };
        check(
            "smooth_s",
            self.smooth_s,
            (0.0..=10.0).contains(&self.smooth_s),
            "[0, 10] s",
        )?;
        check(
            "rest_speed",
            self.rest_speed,
            self.rest_speed >= 0.0,
            "[0, inf)",
        )?;
        check(
            "min_peak_speed",
            self.min_peak_speed,
            self.min_peak_speed >= self.rest_speed,
            "[rest_speed, inf)",
        )?;
        check(
            "min_duration_s",
            self.min_duration_s,
            self.min_duration_s >= 0.0,
            "[0, inf) s",
        )?;
        check(
            "max_dip_ratio",
            self.max_dip_ratio,
            self.max_dip_ratio > 0.0 && self.max_dip_ratio <= 1.0,
            "(0, 1]",
        )
    }
}

/// What bounds a piece of a recording (serialised as `{"kind": "clip_start"}`,
/// `{"kind": "rest", "speed": ...}`, ...).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Boundary {
    /// The first frame of the recording.
    ClipStart,
    /// The last frame of the recording.
    ClipEnd,
    /// The slowest frame of a rest (speed below `rest_speed`).
    Rest {
        /// Speed there, data unit per second.
        speed: f64,
    },
    /// A deep local minimum of the speed between two movements.
    Dip {
        /// Speed there, data unit per second.
        speed: f64,
        /// Speed over the lower neighbouring peak.
        ratio: f64,
    },
}

impl fmt::Display for Boundary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ClipStart => write!(f, "recording start"),
            Self::ClipEnd => write!(f, "recording end"),
            Self::Rest { speed } => write!(f, "rest ({speed:.3}/s)"),
            Self::Dip { speed, ratio } => write!(f, "dip ({speed:.3}/s, {ratio:.2} of peak)"),
        }
    }
}

/// What became of a piece (serialised as `{"kind": "kept", "id": ...}`,
/// `{"kind": "too_slow"}`, `{"kind": "too_short"}`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Verdict {
    /// Kept as a movement, under this demo id (`<clip>#<k>`).
    Kept {
        /// The new demo's id.
        id: String,
    },
    /// Dropped: its peak speed is below `min_peak_speed`.
    TooSlow,
    /// Dropped: shorter than `min_duration_s`.
    TooShort,
}

/// One piece of a recording between two cuts.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SegmentRecord {
    /// The recording's demo id.
    pub clip: String,
    /// First and last frame (inclusive, indices into the recording) after
    /// trimming.
    pub frames: (usize, usize),
    /// First and last frame between the cuts, before trimming.
    pub cut: (usize, usize),
    /// Times of `frames`, seconds.
    pub times: (f64, f64),
    /// Largest smoothed speed within `frames`, data unit per second.
    pub peak_speed: f64,
    /// What bounds the piece at its start and its end.
    pub bounds: (Boundary, Boundary),
    /// Kept or why not.
    pub verdict: Verdict,
}

impl SegmentRecord {
    /// `times.1 − times.0`, seconds.
    pub fn duration(&self) -> f64 {
        self.times.1 - self.times.0
    }
}

/// Every piece of every recording, with the settings that cut them
/// (serialisable: `mimic-learner segment --json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SegmentReport {
    /// The thresholds used.
    pub options: SegmentOptions,
    /// The tracked joint (chains) or `None` (points).
    pub by: Option<String>,
    /// Each recording's id and number of frames, in input order.
    pub clips: Vec<(String, usize)>,
    /// The pieces, recording by recording, in time order.
    pub records: Vec<SegmentRecord>,
}

impl SegmentReport {
    /// Number of kept movements of recording `clip` (all recordings: `None`).
    pub fn kept(&self, clip: Option<&str>) -> usize {
        self.count(clip, |v| matches!(v, Verdict::Kept { .. }))
    }

    fn count(&self, clip: Option<&str>, f: impl Fn(&Verdict) -> bool) -> usize {
        self.records
            .iter()
            .filter(|r| clip.is_none_or(|c| r.clip == c) && f(&r.verdict))
            .count()
    }
}

impl fmt::Display for SegmentReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let o = &self.options;
        let slow = |v: &Verdict| *v == Verdict::TooSlow;
        let short = |v: &Verdict| *v == Verdict::TooShort;
        writeln!(
            f,
            "segmented {} recording(s){} at speed minima (smoothing {} s, rest below {}/s, \
             peak at least {}/s, at least {} s, dips at most {} of the lower peak): \
             {} movement(s) kept, {} piece(s) too slow, {} too short",
            self.clips.len(),
            self.by
                .as_ref()
                .map(|j| format!(" by {j}"))
                .unwrap_or_default(),
            o.smooth_s,
            o.rest_speed,
            o.min_peak_speed,
            o.min_duration_s,
            o.max_dip_ratio,
            self.kept(None),
            self.count(None, slow),
            self.count(None, short),
        )?;
        for (clip, frames) in &self.clips {
            writeln!(
                f,
                "{clip} ({frames} frames): {} kept, {} too slow, {} too short",
                self.kept(Some(clip)),
                self.count(Some(clip), slow),
                self.count(Some(clip), short),
            )?;
            for r in self.records.iter().filter(|r| &r.clip == clip) {
                let what = match &r.verdict {
                    Verdict::Kept { id } => format!("kept as {id}"),
                    Verdict::TooSlow => "dropped: too slow".to_owned(),
                    Verdict::TooShort => "dropped: too short".to_owned(),
                };
                writeln!(
                    f,
                    "  frames {}-{} ({:.2}-{:.2} s, {:.2} s), peak {:.3}/s, from {} to {}: {what}",
                    r.frames.0,
                    r.frames.1,
                    r.times.0,
                    r.times.1,
                    r.duration(),
                    r.peak_speed,
                    r.bounds.0,
                    r.bounds.1,
                )?;
            }
        }
        Ok(())
    }
}

/// Smoothed speed of `track` at times `t` (step 1 of the
/// [module documentation](self)), data unit per second, one value per frame.
/// `t` must be strictly increasing and as long as `track`.
pub fn speed_profile(t: &[f64], track: &[Vector3<f64>], smooth_s: f64) -> Vec<f64> {
    let n = t.len().min(track.len());
    if n < 2 {
        return vec![0.0; n];
    }
    let smooth: Vec<Vector3<f64>> = if smooth_s > 0.0 {
        // 3σ, with room for the rounding of sampled times so that evenly spaced
        // frames get symmetric windows.
        let reach = 3.0 * smooth_s * (1.0 + 1e-9);
        let mut lo = 0;
        (0..n)
            .map(|i| {
                while t[i] - t[lo] > reach {
                    lo += 1;
                }
                let (mut sum, mut weight) = (Vector3::zeros(), 0.0);
                for k in lo..n {
                    let d = t[k] - t[i];
                    if d > reach {
                        break;
                    }
                    let w = (-0.5 * (d / smooth_s).powi(2)).exp();
                    sum += track[k] * w;
                    weight += w;
                }
                sum / weight
            })
            .collect()
    } else {
        track[..n].to_vec()
    };
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            (smooth[b] - smooth[a]).norm() / (t[b] - t[a])
        })
        .collect()
}

/// Index of the largest value of `s[range]` (first of equals).
fn argmax(s: &[f64], a: usize, b: usize) -> usize {
    (a..=b).fold(a, |m, i| if s[i] > s[m] { i } else { m })
}

/// Index of the smallest value of `s[range]` (first of equals).
fn argmin(s: &[f64], a: usize, b: usize) -> usize {
    (a..=b).fold(a, |m, i| if s[i] < s[m] { i } else { m })
}

/// The pieces of one recording (steps 1-5 of the [module documentation](self)),
/// with `clip` as their recording id and kept ones named `<clip>#<k>`.
pub fn find_movements(
    clip: &str,
    t: &[f64],
    track: &[Vector3<f64>],
    opts: &SegmentOptions,
) -> Result<Vec<SegmentRecord>, DemoError> {
    opts.validate()?;
    if t.len() != track.len() || t.is_empty() || t.windows(2).any(|w| !(w[1] > w[0])) {
        return Err(DemoError::BadDemo {
            demo: clip.to_owned(),
            problem: format!(
                "segmentation needs one position per time and increasing times ({} times, {} positions)",
                t.len(),
                track.len()
            ),
        });
    }
    let s = speed_profile(t, track, opts.smooth_s);
    let n = s.len();
    let last = n - 1;
    let rest = opts.rest_speed;

    // Step 2: one cut per interior rest run.
    let mut cuts: Vec<(usize, Boundary)> = vec![(0, Boundary::ClipStart)];
    let mut i = 0;
    while i < n {
        if s[i] < rest {
            let a = i;
            while i + 1 < n && s[i + 1] < rest {
                i += 1;
            }
            if a > 0 && i < last {
                let m = argmin(&s, a, i);
                cuts.push((m, Boundary::Rest { speed: s[m] }));
            }
        }
        i += 1;
    }
    cuts.push((last, Boundary::ClipEnd));

    // Step 3: deep dips between rest cuts.
    let mut all = Vec::with_capacity(cuts.len());
    for w in cuts.windows(2) {
        let ((a, ba), (b, _)) = (w[0], w[1]);
        all.push((a, ba));
        let mut dips: Vec<usize> = (a + 1..b)
            .filter(|&i| s[i] >= rest && s[i] < s[i - 1] && s[i] <= s[i + 1])
            .collect();
        loop {
            let ratio = |k: usize, dips: &[usize]| {
                let lo = if k == 0 { a } else { dips[k - 1] };
                let hi = if k + 1 == dips.len() { b } else { dips[k + 1] };
                let d = dips[k];
                let peak = s[argmax(&s, lo, d)].min(s[argmax(&s, d, hi)]);
                if peak > 0.0 { s[d] / peak } else { 1.0 }
            };
            let worst = (0..dips.len()).map(|k| (k, ratio(k, &dips))).fold(
                None,
                |m: Option<(usize, f64)>, (k, r)| match m {
                    Some((_, mr)) if mr >= r => m,
                    _ => Some((k, r)),
                },
            );
            match worst {
                Some((k, r)) if r > opts.max_dip_ratio => {
                    dips.remove(k);
                }
                _ => {
                    for k in 0..dips.len() {
                        let d = dips[k];
                        all.push((
                            d,
                            Boundary::Dip {
                                speed: s[d],
                                ratio: ratio(k, &dips),
                            },
                        ));
                    }
                    break;
                }
            }
        }
    }
    all.push((last, Boundary::ClipEnd));

    // Steps 4-5: trim and judge each piece.
    let mut out = Vec::new();
    let mut k = 0;
    for w in all.windows(2) {
        let ((a, ba), (b, bb)) = (w[0], w[1]);
        if b <= a {
            continue;
        }
        let mut start = a;
        while start < b && s[start] < rest && s[start + 1] < rest {
            start += 1;
        }
        let mut end = b;
        while end > start && s[end] < rest && s[end - 1] < rest {
            end -= 1;
        }
        let peak = s[argmax(&s, start, end)];
        let duration = t[end] - t[start];
        let verdict = if peak < opts.min_peak_speed {
            Verdict::TooSlow
        } else if duration < opts.min_duration_s {
            Verdict::TooShort
        } else {
            k += 1;
            Verdict::Kept {
                id: format!("{clip}#{k}"),
            }
        };
        out.push(SegmentRecord {
            clip: clip.to_owned(),
            frames: (start, end),
            cut: (a, b),
            times: (t[start], t[end]),
            peak_speed: peak,
            bounds: (ba, bb),
            verdict,
        });
    }
    Ok(out)
}

/// Splits chain recordings into movements by the speed of joint `by`; returns the
/// kept movements (all joints, frames [`SegmentRecord::frames`], original times)
/// and the report.
pub fn segment_chains(
    demos: &[ChainDemo],
    by: &str,
    opts: &SegmentOptions,
) -> Result<(Vec<ChainDemo>, SegmentReport), DemoError> {
    let mut report = SegmentReport {
        options: *opts,
        by: Some(by.to_owned()),
        clips: Vec::new(),
        records: Vec::new(),
    };
    let mut out = Vec::new();
    for d in demos {
        let j = d.joint_index(by)?;
        let records = find_movements(&d.id, &d.t, &d.track(j), opts)?;
        for r in &records {
            if let Verdict::Kept { id } = &r.verdict {
                out.push(d.slice(r.frames.0..r.frames.1 + 1, id.clone()));
            }
        }
        report.clips.push((d.id.clone(), d.len()));
        report.records.extend(records);
    }
    Ok((out, report))
}

/// Splits point recordings into movements by their speed; returns the kept
/// movements and the report.
pub fn segment_points(
    demos: &[PointDemo],
    opts: &SegmentOptions,
) -> Result<(Vec<PointDemo>, SegmentReport), DemoError> {
    let mut report = SegmentReport {
        options: *opts,
        by: None,
        clips: Vec::new(),
        records: Vec::new(),
    };
    let mut out = Vec::new();
    for d in demos {
        let records = find_movements(&d.id, &d.t, &d.points, opts)?;
        for r in &records {
            if let Verdict::Kept { id } = &r.verdict {
                out.push(d.slice(r.frames.0..r.frames.1 + 1, id.clone()));
            }
        }
        report.clips.push((d.id.clone(), d.len()));
        report.records.extend(records);
    }
    Ok((out, report))
}

/// [`segment_chains`] (by joint `by`, which chains need) or [`segment_points`],
/// as the set is.
pub fn segment_at_speed_minima(
    set: &DemoSet,
    by: Option<&str>,
    opts: &SegmentOptions,
) -> Result<(DemoSet, SegmentReport), DemoError> {
    match set {
        DemoSet::Points(d) => segment_points(d, opts).map(|(d, r)| (DemoSet::Points(d), r)),
        DemoSet::Chains(d) => {
            let Some(by) = by else {
                return Err(DemoError::NoSegmentJoint {
                    known: d.first().map(|d| d.joints.join(",")).unwrap_or_default(),
                });
            };
            segment_chains(d, by, opts).map(|(d, r)| (DemoSet::Chains(d), r))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Minimum-jerk position profile on [0, 1].
    fn mj(tau: f64) -> f64 {
        let t = tau.clamp(0.0, 1.0);
        t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
    }

    /// Times, track, and each reach's (start, end) frame.
    type Reaches = (Vec<f64>, Vec<Vector3<f64>>, Vec<(usize, usize)>);

    /// Straight minimum-jerk reaches of the given (duration, target, pause after)
    /// at 30 fps, superposed (a negative pause overlaps the next reach with this
    /// one, as co-articulated human reaches do), with uniform tracker jitter of
    /// ±`noise` m; returns times, track and each reach's (start, end) frame.
    fn reaches(plan: &[(f64, Vector3<f64>, f64)], noise: f64, seed: u64) -> Reaches {
        let fps = 30.0;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut from = Vector3::zeros();
        let mut clock = 0.5; // initial rest
        let mut pieces = Vec::new();
        for &(dur, to, pause) in plan {
            pieces.push((clock, dur, to - from));
            clock += dur + pause;
            from = to;
        }
        let end = pieces.iter().map(|p| p.0 + p.1).fold(0.0, f64::max) + 0.5;
        let frames = (end * fps) as usize;
        let (mut t, mut x) = (Vec::new(), Vec::new());
        for i in 0..frames {
            let ti = i as f64 / fps;
            let p: Vector3<f64> = pieces
                .iter()
                .map(|&(a, d, step)| step * mj((ti - a) / d))
                .sum();
            let jitter = Vector3::from_fn(|_, _| noise * (rng.random::<f64>() - 0.5) * 2.0);
            t.push(ti);
            x.push(p + jitter);
        }
        let idx = pieces
            .iter()
            .map(|&(a, d, _)| ((a * fps).round() as usize, ((a + d) * fps).round() as usize))
            .collect();
        (t, x, idx)
    }

    #[test]
    fn finds_concatenated_reaches_with_pauses_and_without() {
        let v = Vector3::new;
        // Three reaches with pauses, then two that overlap by 0.3 s (the second
        // starts before the first has stopped): the dip between those cuts.
        let plan = [
            (0.8, v(0.3, 0.0, 0.0), 0.6),
            (1.0, v(0.3, 0.35, 0.0), 0.8),
            (0.7, v(0.1, 0.2, 0.1), 0.5),
            (0.9, v(0.4, 0.2, 0.1), -0.3),
            (0.9, v(0.1, -0.1, 0.0), 0.7),
        ];
        let (t, x, truth) = reaches(&plan, 0.002, 7);
        let recs = find_movements("clip", &t, &x, &SegmentOptions::default()).unwrap();
        let kept: Vec<&SegmentRecord> = recs
            .iter()
            .filter(|r| matches!(r.verdict, Verdict::Kept { .. }))
            .collect();
        assert_eq!(kept.len(), 5, "{recs:#?}");
        for (k, (r, &(a, b))) in kept.iter().zip(&truth).enumerate() {
            assert_eq!(
                r.verdict,
                Verdict::Kept {
                    id: format!("clip#{}", k + 1)
                }
            );
            if k == 3 || k == 4 {
                continue;
            }
            // Onset/offset by the rest threshold on a minimum-jerk profile of
            // 0.3-0.6 m/s peak: within a few frames of the true ends.
            assert!(
                r.frames.0.abs_diff(a) <= 5 && r.frames.1.abs_diff(b) <= 5,
                "{k}: {r:?} vs {a}-{b}"
            );
        }
        assert!(matches!(kept[0].bounds.1, Boundary::Rest { .. }));
        // The overlapping pair is cut at a dip inside the overlap.
        assert!(
            matches!(kept[3].bounds.1, Boundary::Dip { .. }),
            "{:?}",
            kept[3]
        );
        assert_eq!(kept[3].frames.1, kept[4].frames.0);
        assert!(
            kept[3].frames.1 > truth[4].0 && kept[3].frames.1 < truth[3].1,
            "{:?} {truth:?}",
            kept[3]
        );
        assert!(
            kept[3].frames.0.abs_diff(truth[3].0) <= 5
                && kept[4].frames.1.abs_diff(truth[4].1) <= 5
        );
    }

    #[test]
    fn drops_slow_and_short_pieces_and_reports_them() {
        let v = Vector3::new;
        // A 4 cm fidget (peak about 0.1 m/s: too slow) between two reaches.
        let plan = [
            (0.9, v(0.3, 0.0, 0.0), 0.8),
            (0.7, v(0.3, 0.04, 0.0), 0.8),
            (0.9, v(0.0, 0.0, 0.0), 0.6),
        ];
        let (t, x, _) = reaches(&plan, 0.001, 3);
        let demo = PointDemo {
            id: "rec".into(),
            dim: 3,
            t,
            points: x,
        };
        let (kept, report) =
            segment_points(std::slice::from_ref(&demo), &SegmentOptions::default()).unwrap();
        assert_eq!(
            kept.iter().map(|d| d.id.as_str()).collect::<Vec<_>>(),
            ["rec#1", "rec#2"]
        );
        assert_eq!(report.kept(Some("rec")), 2);
        assert_eq!(
            report
                .records
                .iter()
                .filter(|r| r.verdict == Verdict::TooSlow)
                .count(),
            1
        );
        let text = report.to_string();
        assert!(
            text.contains("2 movement(s) kept, 1 piece(s) too slow, 0 too short"),
            "{text}"
        );
        assert!(
            text.contains("kept as rec#2") && text.contains("dropped: too slow"),
            "{text}"
        );
        // A kept movement starts and ends at rest and keeps the original times.
        let first = &kept[0];
        assert!(first.t[0] > 0.3 && first.t[0] < 0.55, "{}", first.t[0]);
        // With a long minimum duration the reaches go too.
        let strict = SegmentOptions {
            min_duration_s: 5.0,
            ..SegmentOptions::default()
        };
        let (kept, report) = segment_points(&[demo], &strict).unwrap();
        assert!(kept.is_empty());
        assert_eq!(
            report
                .records
                .iter()
                .filter(|r| r.verdict == Verdict::TooShort)
                .count(),
            2
        );
    }

    #[test]
    fn chains_segment_by_the_named_joint() {
        let v = Vector3::new;
        let (t, x, _) = reaches(
            &[(0.8, v(0.3, 0.0, 0.0), 0.5), (0.8, v(0.0, 0.0, 0.0), 0.5)],
            0.0,
            1,
        );
        let demo = ChainDemo {
            id: "c".into(),
            joints: vec!["shoulder".into(), "wrist".into()],
            t: t.clone(),
            frames: x.iter().map(|p| vec![v(0.0, 0.0, 0.5), *p]).collect(),
        };
        let set = DemoSet::Chains(vec![demo]);
        let (out, report) =
            segment_at_speed_minima(&set, Some("wrist"), &SegmentOptions::default()).unwrap();
        assert_eq!(out.ids(), ["c#1", "c#2"]);
        assert_eq!(report.by.as_deref(), Some("wrist"));
        // By the (still) shoulder nothing moves.
        let (out, _) =
            segment_at_speed_minima(&set, Some("shoulder"), &SegmentOptions::default()).unwrap();
        assert!(out.is_empty());
        assert_eq!(
            segment_at_speed_minima(&set, None, &SegmentOptions::default())
                .unwrap_err()
                .to_string(),
            "name the joint to segment chains by (one of shoulder,wrist)"
        );
        assert!(segment_at_speed_minima(&set, Some("hip"), &SegmentOptions::default()).is_err());
    }

    #[test]
    fn the_report_serialises_as_segment_json_prints_it() {
        let v = Vector3::new;
        let (t, x, _) = reaches(&[(0.8, v(0.3, 0.0, 0.0), 0.5)], 0.0, 1);
        let recs = find_movements("c", &t, &x, &SegmentOptions::default()).unwrap();
        let report = SegmentReport {
            options: SegmentOptions::default(),
            by: Some("wrist".into()),
            clips: vec![("c".into(), t.len())],
            records: recs,
        };
        let j = serde_json::to_value(&report).unwrap();
        assert_eq!(j["clips"], serde_json::json!([["c", t.len()]]));
        assert_eq!(j["options"]["rest_speed"], 0.03);
        let kept = j["records"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["verdict"]["kind"] == "kept")
            .unwrap();
        assert_eq!(kept["verdict"]["id"], "c#1");
        assert_eq!(kept["bounds"][0]["kind"], "clip_start");
        assert!(kept["frames"][1].as_u64().unwrap() > kept["frames"][0].as_u64().unwrap());
        assert!(kept["peak_speed"].as_f64().unwrap() > 0.15);
    }

    #[test]
    fn options_are_checked() {
        let bad = SegmentOptions {
            max_dip_ratio: 0.0,
            ..SegmentOptions::default()
        };
        assert_eq!(
            find_movements("c", &[0.0], &[Vector3::zeros()], &bad)
                .unwrap_err()
                .to_string(),
            "segmentation option max_dip_ratio = 0 is not in (0, 1]"
        );
        let bad = SegmentOptions {
            min_peak_speed: 0.01,
            ..SegmentOptions::default()
        };
        assert!(bad.validate().is_err());
        // A single frame is one (slow) piece, not an error.
        let r =
            find_movements("c", &[0.0], &[Vector3::zeros()], &SegmentOptions::default()).unwrap();
        assert!(r.is_empty() || r[0].verdict == Verdict::TooSlow);
    }

    /// The real reaches of `data/human-arm/` (outside the repository, so not
    /// run by default): `cargo test -p mimic-human real_reaches -- --ignored
    /// --nocapture` prints the report.
    #[test]
    #[ignore = "reads ../shared/data/human-arm/human1.csv beside the repository"]
    fn real_reaches_segment() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../shared/data/human-arm/human1.csv");
        let demos =
            crate::demos::read_chains_csv(&path, &crate::demos::ReadOptions::with_fps(30.0))
                .unwrap();
        assert_eq!(demos.len(), 10);
        let (moves, report) =
            segment_chains(&demos, "R_wrist", &SegmentOptions::default()).unwrap();
        println!("{report}");
        for clip in &report.clips {
            assert!(
                report.kept(Some(&clip.0)) >= 1,
                "{} has no movement",
                clip.0
            );
        }
        let durations: Vec<f64> = moves.iter().map(|m| m.t[m.len() - 1] - m.t[0]).collect();
        let mean = durations.iter().sum::<f64>() / durations.len() as f64;
        println!("{} movements, mean duration {mean:.2} s", moves.len());
    }

    #[test]
    fn speed_profile_of_uniform_motion() {
        let t: Vec<f64> = (0..50).map(|i| f64::from(i) * 0.1).collect();
        let x: Vec<Vector3<f64>> = t.iter().map(|&t| Vector3::new(2.0 * t, 0.0, 0.0)).collect();
        let s = speed_profile(&t, &x, 0.0);
        assert!(s.iter().all(|v| (v - 2.0).abs() < 1e-12));
        // Smoothing keeps a constant velocity away from the ends.
        let s = speed_profile(&t, &x, 0.2);
        assert!(s[10..40].iter().all(|v| (v - 2.0).abs() < 1e-9), "{s:?}");
    }
}
