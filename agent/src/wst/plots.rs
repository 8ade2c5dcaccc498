//! The report's figures, as PNG files drawn with `plotters` (bitmap backend):
//!
//! - `belief.png`: the belief of every goal over time in one collaborative run (thesis fig. 6.8
//!   in numbers);
//! - `velocity.png`: the linear velocity the user asked for (`D(u)`) and the one sent to the
//!   motors, in a manual and a collaborative run of the same task and user (fig. 6.9);
//! - `entropy_errors.png`: histograms of the forward axis' prediction errors of one user in
//!   manual and collaborative mode, with the α bin edges (fig. 6.10).
//!
//! Text needs a TrueType font; without fontconfig, plotters' `ab_glyph` backend is given one read
//! at run time: `$WHEELCHAIR_FONT`, else DejaVu Sans in the usual Debian/Arch/Fedora places
//! (`fonts-dejavu-core` on Debian). Without a font the plots are skipped, and the report says so.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use super::battery::RunResult;

/// Where DejaVu Sans usually is.
const FONT_PATHS: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
];

/// Registers a font for `sans-serif` once; the error says where it looked.
pub fn ensure_font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            let candidates: Vec<PathBuf> = std::env::var_os("WHEELCHAIR_FONT")
                .map(PathBuf::from)
                .into_iter()
                .chain(FONT_PATHS.iter().map(PathBuf::from))
                .collect();
            let bytes = candidates
                .iter()
                .find_map(|p| std::fs::read(p).ok())
                .ok_or_else(|| {
                    format!(
                        "no TrueType font for the plots (set WHEELCHAIR_FONT, or install \
                         fonts-dejavu-core); looked at {}",
                        candidates
                            .iter()
                            .map(|p| p.display().to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                })?;
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            register_font("sans-serif", FontStyle::Normal, bytes)
                .map_err(|_| "the font file is not a TrueType font plotters can read".to_string())
        })
        .clone()
}

type DrawResult = Result<(), String>;

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// `belief.png`: one line per goal.
pub fn belief(run: &RunResult, file: &Path) -> DrawResult {
    ensure_font()?;
    let root = BitMapBackend::new(file, (900, 450)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let t_max = run.trace.t_s.last().copied().unwrap_or(1.0).max(0.1);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Belief over time — task {} ({}), user {}",
                run.task,
                run.variant.as_str(),
                run.user.index + 1
            ),
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..t_max, 0.0..1.0)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("b(g)")
        .draw()
        .map_err(err)?;
    for (i, (goal, series)) in run.trace.beliefs.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let points: Vec<(f64, f64)> = run
            .trace
            .t_s
            .iter()
            .zip(series)
            .filter(|(_, p)| p.is_finite())
            .map(|(t, p)| (*t, *p))
            .collect();
        chart
            .draw_series(LineSeries::new(points, color.stroke_width(2)))
            .map_err(err)?
            .label(goal.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

/// `velocity.png`: user vs sent v, one panel per run.
pub fn velocity(runs: &[&RunResult], file: &Path) -> DrawResult {
    ensure_font()?;
    let root = BitMapBackend::new(file, (900, 300 * runs.len().max(1) as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let panels = root.split_evenly((runs.len().max(1), 1));
    for (run, panel) in runs.iter().zip(panels.iter()) {
        let t_max = run.trace.t_s.last().copied().unwrap_or(1.0).max(0.1);
        let v = |s: &[f64]| s.iter().copied().fold(0.0_f64, |a, b| a.max(b.abs()));
        let v_max = v(&run.trace.v_user_mps)
            .max(v(&run.trace.v_safe_mps))
            .max(0.1)
            * 1.1;
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!(
                    "Linear velocity — task {} ({}), user {}",
                    run.task,
                    run.variant.as_str(),
                    run.user.index + 1
                ),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..t_max, -v_max..v_max)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("v (m/s)")
            .draw()
            .map_err(err)?;
        for (series, color, label) in [
            (&run.trace.v_user_mps, PALETTE[0], "user (joystick)"),
            (&run.trace.v_safe_mps, PALETTE[1], "sent to the motors"),
        ] {
            let points: Vec<(f64, f64)> = run
                .trace
                .t_s
                .iter()
                .copied()
                .zip(series.iter().copied())
                .collect();
            chart
                .draw_series(LineSeries::new(points, color.stroke_width(2)))
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)
}

/// `entropy_errors.png`: one panel per `(title, errors, α)`, errors binned at α/4 over ±5α
/// (the outer bins collect the rest), the entropy bins' edges drawn.
pub fn error_histograms(panels: &[(String, Vec<f64>, f64)], file: &Path) -> DrawResult {
    ensure_font()?;
    let root =
        BitMapBackend::new(file, (900, 300 * panels.len().max(1) as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for ((title, errors, alpha), area) in panels.iter().zip(areas.iter()) {
        let alpha = if *alpha > 0.0 { *alpha } else { 1.0 };
        const PER_ALPHA: f64 = 4.0;
        let half_bins = (5.0 * PER_ALPHA) as i64;
        let mut counts = vec![0u64; (2 * half_bins) as usize];
        for e in errors {
            let k = ((e / alpha) * PER_ALPHA).floor() as i64;
            let k = k.clamp(-half_bins, half_bins - 1) + half_bins;
            if let Some(c) = counts.get_mut(k as usize) {
                *c += 1;
            }
        }
        let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.1;
        let mut chart = ChartBuilder::on(area)
            .caption(title.as_str(), ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(-5.0 * alpha..5.0 * alpha, 0.0..top)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(format!("forward-axis prediction error (α = {alpha:.3})"))
            .y_desc("instances")
            .draw()
            .map_err(err)?;
        let width = alpha / PER_ALPHA;
        chart
            .draw_series(counts.iter().enumerate().map(|(k, c)| {
                let x0 = (k as f64 - half_bins as f64) * width;
                Rectangle::new([(x0, 0.0), (x0 + width, *c as f64)], PALETTE[0].filled())
            }))
            .map_err(err)?;
        for edge in [-5.0, -2.5, -1.0, -0.5, 0.5, 1.0, 2.5, 5.0] {
            let x = edge * alpha;
            chart
                .draw_series(LineSeries::new(
                    vec![(x, 0.0), (x, top)],
                    PALETTE[1].stroke_width(1),
                ))
                .map_err(err)?;
        }
    }
    root.present().map_err(err)
}
