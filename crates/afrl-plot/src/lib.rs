//! PNG charts for afrl: line charts (membership functions, training curves) and heat maps
//! (control surfaces). Text is drawn with DejaVu Sans embedded from the `dejavu` crate, so no
//! system font library is needed.

pub mod raster;

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("plotting failed: {0}")]
    Draw(String),
    #[error("nothing to plot: {0}")]
    Empty(&'static str),
}

fn draw_err<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError::Draw(format!("{e:?}"))
}

const FONT: &str = "sans-serif";

fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
    });
    if ok { Ok(()) } else { Err(PlotError::Draw("embedded font could not be loaded".into())) }
}

/// One named curve of a line chart.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

#[derive(Clone, Debug)]
pub struct Chart<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    /// Axis ranges; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    pub size: (u32, u32),
}

impl<'a> Chart<'a> {
    pub fn new(title: &'a str, x_label: &'a str, y_label: &'a str) -> Self {
        Chart { title, x_label, y_label, x_range: None, y_range: None, size: (900, 560) }
    }
}

fn span(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi {
        return None;
    }
    if lo == hi { Some((lo - 0.5, hi + 0.5)) } else { Some((lo, hi)) }
}

type Plane<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Captioned axes with labels and grid, shared by every chart kind.
fn plane<'a, 'b>(area: &'a DrawingArea<BitMapBackend<'b>, Shift>, chart: &Chart, xr: (f64, f64), yr: (f64, f64)) -> Result<Plane<'a, 'b>, PlotError> {
    let mut ctx = ChartBuilder::on(area)
        .caption(chart.title, (FONT, 24))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(draw_err)?;
    ctx.configure_mesh().x_desc(chart.x_label).y_desc(chart.y_label).label_style((FONT, 14)).draw().map_err(draw_err)?;
    Ok(ctx)
}

/// Draws series as lines with a legend and writes a PNG.
pub fn line_chart(path: &Path, chart: &Chart, series: &[Series]) -> Result<(), PlotError> {
    ensure_font()?;
    let all = || series.iter().flat_map(|s| s.points.iter());
    let xr = chart.x_range.or_else(|| span(all().map(|p| p.0))).ok_or(PlotError::Empty("no finite x values"))?;
    let yr = chart.y_range.or_else(|| span(all().map(|p| p.1))).ok_or(PlotError::Empty("no finite y values"))?;
    let root = BitMapBackend::new(path, chart.size).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let mut ctx = plane(&root, chart, xr, yr)?;
    for (k, s) in series.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
        ctx.draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(draw_err)?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
    }
    if series.iter().any(|s| !s.label.is_empty()) {
        ctx.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .draw()
            .map_err(draw_err)?;
    }
    root.present().map_err(draw_err)
}

/// A mean curve with a shaded band around it (e.g. min..max over seeds).
#[derive(Clone, Debug)]
pub struct Band {
    pub label: String,
    pub mean: Vec<(f64, f64)>,
    /// (x, low, high), in increasing x.
    pub band: Vec<(f64, f64, f64)>,
}

/// Draws each band as a translucent area under its mean line, with a legend, and writes a PNG.
pub fn band_chart(path: &Path, chart: &Chart, bands: &[Band]) -> Result<(), PlotError> {
    ensure_font()?;
    let xs = || bands.iter().flat_map(|b| b.mean.iter().map(|p| p.0).chain(b.band.iter().map(|p| p.0)));
    let ys = || bands.iter().flat_map(|b| b.mean.iter().map(|p| p.1).chain(b.band.iter().flat_map(|p| [p.1, p.2])));
    let xr = chart.x_range.or_else(|| span(xs())).ok_or(PlotError::Empty("no finite x values"))?;
    let yr = chart.y_range.or_else(|| span(ys())).ok_or(PlotError::Empty("no finite y values"))?;
    let root = BitMapBackend::new(path, chart.size).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let mut ctx = plane(&root, chart, xr, yr)?;
    for (k, b) in bands.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        let ok = |v: &f64| v.is_finite();
        let mut outline: Vec<(f64, f64)> = b.band.iter().filter(|p| ok(&p.0) && ok(&p.2)).map(|p| (p.0, p.2)).collect();
        outline.extend(b.band.iter().rev().filter(|p| ok(&p.0) && ok(&p.1)).map(|p| (p.0, p.1)));
        if outline.len() >= 3 {
            ctx.draw_series(std::iter::once(Polygon::new(outline, color.mix(0.18).filled()))).map_err(draw_err)?;
        }
        let pts: Vec<(f64, f64)> = b.mean.iter().copied().filter(|p| ok(&p.0) && ok(&p.1)).collect();
        ctx.draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(draw_err)?
            .label(b.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
    }
    ctx.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).label_font((FONT, 14)).draw().map_err(draw_err)?;
    root.present().map_err(draw_err)
}

/// The one colour map of afrl's pictures: a perceptually ordered blue-green-yellow ramp for
/// t in [0, 1] (viridis-like), as RGB in [0, 1]; NaN is grey.
pub fn ramp(t: f64) -> [f64; 3] {
    if !t.is_finite() {
        return [0.78, 0.78, 0.78];
    }
    let stops = [[0.27, 0.00, 0.33], [0.23, 0.32, 0.55], [0.13, 0.57, 0.55], [0.37, 0.79, 0.38], [0.99, 0.91, 0.14]];
    let x = t.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let k = (x.floor() as usize).min(stops.len() - 2);
    let f = x - k as f64;
    std::array::from_fn(|c| stops[k][c] * (1.0 - f) + stops[k + 1][c] * f)
}

fn heat(t: f64) -> RGBColor {
    let c = ramp(t).map(|v| (v * 255.0) as u8);
    RGBColor(c[0], c[1], c[2])
}

/// Draws `z[j][i]` at (`xs[i]`, `ys[j]`) as coloured cells with a colour bar and writes a PNG.
pub fn heatmap(path: &Path, chart: &Chart, z_label: &str, xs: &[f64], ys: &[f64], z: &[Vec<f64>]) -> Result<(), PlotError> {
    ensure_font()?;
    if xs.len() < 2 || ys.len() < 2 || z.len() != ys.len() || z.iter().any(|row| row.len() != xs.len()) {
        return Err(PlotError::Empty("heat map needs a grid of at least 2 x 2 values matching its axes"));
    }
    let (zlo, zhi) = span(z.iter().flatten().copied()).ok_or(PlotError::Empty("no finite z values"))?;
    let root = BitMapBackend::new(path, chart.size).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let (main, bar) = root.split_horizontally(chart.size.0.saturating_sub(110));
    let xr = (xs[0], xs[xs.len() - 1]);
    let yr = (ys[0], ys[ys.len() - 1]);
    let mut ctx = plane(&main, chart, xr, yr)?;
    let half = |v: &[f64], i: usize| -> (f64, f64) {
        let lo = if i == 0 { v[0] } else { 0.5 * (v[i - 1] + v[i]) };
        let hi = if i + 1 == v.len() { v[i] } else { 0.5 * (v[i] + v[i + 1]) };
        (lo, hi)
    };
    let cells = (0..ys.len()).flat_map(|j| (0..xs.len()).map(move |i| (i, j)));
    ctx.draw_series(cells.map(|(i, j)| {
        let (x0, x1) = half(xs, i);
        let (y0, y1) = half(ys, j);
        let t = (z[j][i] - zlo) / (zhi - zlo);
        Rectangle::new([(x0, y0), (x1, y1)], heat(t).filled())
    }))
    .map_err(draw_err)?;
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(50)
        .margin_bottom(60)
        .margin_right(10)
        .y_label_area_size(60)
        .caption(z_label, (FONT, 14))
        .build_cartesian_2d(0.0..1.0, zlo..zhi)
        .map_err(draw_err)?;
    cb.configure_mesh().disable_x_mesh().disable_x_axis().label_style((FONT, 12)).draw().map_err(draw_err)?;
    let steps = 100;
    cb.draw_series((0..steps).map(|k| {
        let a = zlo + (zhi - zlo) * k as f64 / steps as f64;
        let b = zlo + (zhi - zlo) * (k + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], heat(k as f64 / (steps - 1) as f64).filled())
    }))
    .map_err(draw_err)?;
    root.present().map_err(draw_err)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png_size(path: &Path) -> (u32, u32) {
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let be = |o: usize| u32::from_be_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
        (be(16), be(20))
    }

    #[test]
    fn writes_line_chart_and_heatmap_pngs() {
        let dir = std::env::temp_dir().join(format!("afrl-plot-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let s = Series { label: "square".into(), points: (0..50).map(|i| (i as f64 / 10.0, (i as f64 / 10.0).powi(2))).collect() };
        let p = dir.join("line.png");
        line_chart(&p, &Chart::new("curve", "x", "y"), &[s]).unwrap();
        assert_eq!(png_size(&p), (900, 560));
        let xs: Vec<f64> = (0..5).map(|i| i as f64).collect();
        let z: Vec<Vec<f64>> = xs.iter().map(|y| xs.iter().map(|x| x * y).collect()).collect();
        let h = dir.join("heat.png");
        heatmap(&h, &Chart::new("surface", "x", "y"), "z", &xs, &xs, &z).unwrap();
        assert_eq!(png_size(&h), (900, 560));
        assert!(heatmap(&h, &Chart::new("bad", "x", "y"), "z", &xs, &xs[..1], &z).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
