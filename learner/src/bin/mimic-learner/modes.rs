//! `modes`: the mean and ±1, 2, 3 standard deviations along the first modes
//! (the paper's Fig. 6), one panel per mode, projected onto the plane of the
//! mean movement (its two main axes).

use std::path::Path;

use anyhow::{Context, anyhow};
use mimic_human::model::HumanModel;
use mimic_learner::figure_style::{FONT, register_fonts};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use plotters::prelude::*;

/// The two main axes of a point cloud and its centre.
fn plane(points: &[Vector3<f64>]) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let n = points.len().max(1) as f64;
    let c = points.iter().sum::<Vector3<f64>>() / n;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p - c;
        cov += d * d.transpose();
    }
    let e = SymmetricEigen::new(cov);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| e.eigenvalues[b].total_cmp(&e.eigenvalues[a]));
    let u: Vector3<f64> = e.eigenvectors.column(idx[0]).into();
    let v: Vector3<f64> = e.eigenvectors.column(idx[1]).into();
    (c, u, v)
}

/// Draws the figure.
pub fn draw(model: &HumanModel, modes: usize, out: &Path) -> anyhow::Result<()> {
    register_fonts()?;
    let q = model.shape.pca.len();
    let mean = model.canonical_tracks(&vec![0.0; q])?;
    let all: Vec<Vector3<f64>> = mean.iter().flatten().copied().collect();
    let (c, u, v) = plane(&all);
    let proj = |p: &Vector3<f64>| ((p - c).dot(&u), (p - c).dot(&v));
    // Every curve of every panel, to fix common axes.
    let mut panels = Vec::new();
    for m in 0..modes {
        let sd = model.shape.pca.variances[m].max(0.0).sqrt();
        let mut curves = Vec::new();
        for k in [-3i32, -2, -1, 1, 2, 3] {
            let mut b = vec![0.0; q];
            b[m] = f64::from(k) * sd;
            curves.push((k, model.canonical_tracks(&b)?));
        }
        panels.push(curves);
    }
    let (mut lo, mut hi) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for p in panels
        .iter()
        .flatten()
        .flat_map(|(_, t)| t.iter().flatten())
        .chain(all.iter())
    {
        let (x, y) = proj(p);
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    }
    let pad = 0.05 * (hi.0 - lo.0).max(hi.1 - lo.1).max(1e-9);
    let shown = out.display().to_string();
    let root = BitMapBackend::new(out, (420 * modes as u32, 460)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let title = format!(
        "Modes of {} (mean thick; ±1, 2, 3 sd){}",
        if model.joints.is_empty() {
            "the point path".to_owned()
        } else {
            model.joints.join("-")
        },
        if model.synthetic.is_some() {
            " — SYNTHETIC data"
        } else {
            ""
        }
    );
    let root = root
        .titled(&title, (FONT, 18))
        .map_err(|e| anyhow!("{e}"))?;
    let areas = root.split_evenly((1, modes));
    for (m, (area, curves)) in areas.iter().zip(&panels).enumerate() {
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!(
                    "mode {} ({:.1} %)",
                    m + 1,
                    100.0 * model.shape.pca.explained[m]
                ),
                (FONT, 15),
            )
            .margin(8)
            .x_label_area_size(24)
            .y_label_area_size(40)
            .build_cartesian_2d(lo.0 - pad..hi.0 + pad, lo.1 - pad..hi.1 + pad)
            .map_err(|e| anyhow!("{e}"))?;
        chart
            .configure_mesh()
            .label_style((FONT, 10))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        for (k, tracks) in curves {
            let shade = 60 + 50 * (k.unsigned_abs() as u8 - 1);
            let colour = if *k < 0 {
                RGBColor(shade, shade, 255)
            } else {
                RGBColor(255, shade, shade)
            };
            for t in tracks {
                chart
                    .draw_series(LineSeries::new(t.iter().map(&proj), colour.stroke_width(1)))
                    .map_err(|e| anyhow!("{e}"))?;
            }
        }
        for t in &mean {
            chart
                .draw_series(LineSeries::new(t.iter().map(&proj), BLACK.stroke_width(3)))
                .map_err(|e| anyhow!("{e}"))?;
        }
    }
    root.present()
        .map_err(|e| anyhow!("{e}"))
        .with_context(|| format!("writing {shown}"))
}
