//! The trade plot of one scene: frame time against p99 pixel error, a panel per
//! grid, a curve per method, the Pareto front in black (SVG, `plotters`).

use plotters::prelude::*;

use crate::measure::{Case, METHODS};
use crate::report::pareto_flags;

/// Errors below this are drawn at it (the log axis has no 0).
const ERROR_FLOOR: f64 = 1e-6;
const COLOURS: [RGBColor; 7] = [
    RGBColor(200, 60, 40),
    RGBColor(40, 110, 200),
    RGBColor(30, 160, 90),
    RGBColor(150, 60, 180),
    RGBColor(230, 150, 20),
    RGBColor(20, 20, 20),
    RGBColor(120, 120, 120),
];

fn xy(ms: f64, error: f64) -> (f64, f64) {
    (error.max(ERROR_FLOOR), ms)
}

/// The SVG text of the plot of `cases` (one scene, one or more grids).
pub fn trade(scene: &str, cases: &[&Case]) -> Result<String, String> {
    let mut svg = String::new();
    {
        let size = (460 * cases.len().max(1) as u32, 440);
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        for (area, case) in root.split_evenly((1, cases.len().max(1))).iter().zip(cases) {
            panel(area, scene, case).map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

fn panel(area: &Area<'_>, scene: &str, case: &Case) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    let all: Vec<(f64, f64)> = case.points().map(|p| xy(p.median_ms(), p.accuracy.p99_pixel)).collect();
    let (mut ms_lo, mut ms_hi) = (f64::INFINITY, 0.0f64);
    for &(_, ms) in &all {
        ms_lo = ms_lo.min(ms);
        ms_hi = ms_hi.max(ms);
    }
    if all.is_empty() {
        (ms_lo, ms_hi) = (1.0, 10.0);
    }
    // Whole decades, so that the log axis has labels, with room for the legend above.
    ms_lo = 10f64.powf((ms_lo * 0.7).log10().floor());
    ms_hi = 10f64.powf((ms_hi * 4.0).log10().ceil());
    let mut chart = ChartBuilder::on(area)
        .caption(format!("{scene}, {}^3 cells", case.res), ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d((ERROR_FLOOR * 0.5..2.0).log_scale(), (ms_lo..ms_hi).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("p99 pixel error (cells; 1 = more than 1 % of pixels wrong)")
        .y_desc("frame time (ms)")
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .y_labels(8)
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()?;
    for (spec, colour) in METHODS.iter().zip(COLOURS) {
        let curve: Vec<(f64, f64)> = case
            .points()
            .filter(|p| p.method == *spec)
            .map(|p| xy(p.median_ms(), p.accuracy.p99_pixel))
            .collect();
        if curve.is_empty() {
            continue;
        }
        chart
            .draw_series(LineSeries::new(curve.clone(), colour.stroke_width(2)))?
            .label(spec.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
        chart.draw_series(curve.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
    }
    let labels = case.points().filter_map(|p| {
        let m = p.steps?;
        let (x, y) = xy(p.median_ms(), p.accuracy.p99_pixel);
        Some(Text::new(format!("{m}"), (x, y * 1.06), ("sans-serif", 9)))
    });
    chart.draw_series(labels)?;
    let flags = pareto_flags(case);
    let mut front: Vec<(f64, f64)> = all.iter().zip(&flags).filter(|(_, f)| **f).map(|(p, _)| *p).collect();
    front.sort_by(|a, b| a.1.total_cmp(&b.1));
    chart
        .draw_series(LineSeries::new(front.clone(), BLACK.stroke_width(1)))?
        .label("Pareto front")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
    chart.draw_series(front.iter().map(|&p| Circle::new(p, 6, BLACK.stroke_width(1))))?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .border_style(BLACK)
        .background_style(WHITE.mix(0.85))
        .draw()?;
    Ok(())
}
