//! PNG pictures of maps: a field in a colour map with land drawn, a colour bar and annotations.

use anyhow::{Context, Result};
use plotters::prelude::*;
use std::path::Path;

/// Viridis anchors (matplotlib's), interpolated linearly.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 44, 122),
    (59, 81, 139),
    (44, 113, 142),
    (33, 144, 141),
    (39, 173, 129),
    (92, 200, 99),
    (170, 220, 50),
    (253, 231, 37),
];

/// Colour of `v` in [0, 1] (clamped; NaN shows magenta so it cannot pass unnoticed).
pub fn colour(v: f32) -> RGBColor {
    if !v.is_finite() {
        return RGBColor(255, 0, 255);
    }
    let x = f64::from(v.clamp(0.0, 1.0)) * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * f).round() as u8;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

const LAND: RGBColor = RGBColor(176, 160, 128);

/// What to draw: a row-major `size x size` field in [0, 1], row 0 at the bottom (south).
pub struct MapPicture<'a> {
    pub title: String,
    pub size: usize,
    pub values: &'a [f32],
    /// Water cells (`None`: all water).
    pub water: Option<&'a [bool]>,
    /// Marker at a cell (row, col) with its label.
    pub marker: Option<((usize, usize), String)>,
    /// Arrow from the marker along (east, north), in cells.
    pub arrow: Option<(f64, f64)>,
    /// Observed cells to outline (row, col).
    pub observed: &'a [(usize, usize)],
    /// The vessel's path (cells in order), drawn as a line through the cell centres.
    pub path: &'a [(usize, usize)],
    pub colour_bar_label: String,
}

/// Writes the picture as a PNG.
pub fn write_map_png(pic: &MapPicture, path: &Path) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create directory {}", dir.display()))?;
    }
    draw(pic, path).with_context(|| format!("cannot draw PNG {}", path.display()))
}

/// Draws the map, its land, the observed cells, the path and the marker into `area`.
fn draw_map_on<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    pic: &MapPicture,
    caption_size: u32,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let n = pic.size;
    let mut chart = ChartBuilder::on(area)
        .caption(&pic.title, ("sans-serif", caption_size))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(45)
        .build_cartesian_2d(0.0..n as f64, 0.0..n as f64)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("column (x, east) [cells]")
        .y_desc("row (y, north) [cells]")
        .axis_desc_style(("sans-serif", 15))
        .label_style(("sans-serif", 13))
        .draw()?;
    chart.draw_series((0..n * n).map(|i| {
        let (r, c) = (i / n, i % n);
        let water = pic.water.is_none_or(|w| w[i]);
        let fill = if water { colour(pic.values[i]) } else { LAND };
        Rectangle::new(
            [(c as f64, r as f64), (c as f64 + 1.0, r as f64 + 1.0)],
            fill.filled(),
        )
    }))?;
    chart.draw_series(pic.observed.iter().map(|&(r, c)| {
        Rectangle::new(
            [(c as f64, r as f64), (c as f64 + 1.0, r as f64 + 1.0)],
            RED.stroke_width(1),
        )
    }))?;
    if pic.path.len() > 1 {
        let line: Vec<(f64, f64)> = pic
            .path
            .iter()
            .map(|&(r, c)| (c as f64 + 0.5, r as f64 + 0.5))
            .collect();
        // One element per segment: plotters joins a wide polyline with mitres, which at a
        // sharp reversal of the path shoot a long spike across the map.
        chart.draw_series(
            line.windows(2)
                .map(|seg| PathElement::new(seg.to_vec(), WHITE.stroke_width(2))),
        )?;
        if let Some(&(r, c)) = pic.path.last() {
            chart.draw_series(std::iter::once(Circle::new(
                (c as f64 + 0.5, r as f64 + 0.5),
                5,
                RED.filled(),
            )))?;
        }
    }
    if let Some(((r, c), label)) = &pic.marker {
        let at = (*c as f64 + 0.5, *r as f64 + 0.5);
        if let Some((dx, dy)) = pic.arrow {
            let tip = (at.0 + dx, at.1 + dy);
            chart.draw_series(std::iter::once(PathElement::new(
                vec![at, tip],
                WHITE.stroke_width(3),
            )))?;
            chart.draw_series(std::iter::once(Circle::new(tip, 4, WHITE.filled())))?;
        }
        chart.draw_series(std::iter::once(Cross::new(at, 7, WHITE.stroke_width(3))))?;
        chart.draw_series(std::iter::once(Text::new(
            label.clone(),
            (at.0 + 2.0, at.1 + 2.0),
            ("sans-serif", 16).into_font().color(&WHITE),
        )))?;
    }

    Ok(())
}

fn draw(pic: &MapPicture, path: &Path) -> Result<()> {
    let root = BitMapBackend::new(path, (820, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let (map_area, bar_area) = root.split_horizontally(700);
    draw_map_on(&map_area, pic, 20)?;
    let mut bar = ChartBuilder::on(&bar_area)
        .margin_top(40)
        .margin_bottom(50)
        .margin_right(10)
        .y_label_area_size(45)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(&pic.colour_bar_label)
        .axis_desc_style(("sans-serif", 15))
        .label_style(("sans-serif", 13))
        .draw()?;
    let steps = 100;
    bar.draw_series((0..steps).map(|i| {
        let lo = i as f64 / steps as f64;
        let hi = (i + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, lo), (1.0, hi)], colour(lo as f32).filled())
    }))?;
    root.present()?;
    Ok(())
}

/// Several maps side by side (the trajectories of each policy over one scenario).
pub fn write_panels_png(pics: &[MapPicture], columns: usize, path: &Path) -> Result<()> {
    let rows = pics.len().div_ceil(columns.max(1)).max(1);
    let draw = || -> Result<()> {
        let root =
            BitMapBackend::new(path, (480 * columns as u32, 460 * rows as u32)).into_drawing_area();
        root.fill(&WHITE)?;
        let cells = root.split_evenly((rows, columns.max(1)));
        for (pic, area) in pics.iter().zip(cells.iter()) {
            draw_map_on(area, pic, 16)?;
        }
        root.present()?;
        Ok(())
    };
    draw().with_context(|| format!("cannot draw PNG {}", path.display()))
}

/// A labelled line: points (x, mean, std); a std > 0 draws a +-1 std band.
pub type Series = (String, Vec<(f64, f64, f64)>);

/// One chart of lines.
pub struct LinePanel {
    pub title: String,
    pub x_desc: String,
    pub y_desc: String,
    /// Top of the y axis; `None`: 10 % above the highest mean + std.
    pub y_max: Option<f64>,
    pub series: Vec<Series>,
}

/// Line charts side by side (training curves, metrics over decisions).
pub fn write_lines_png(panels: &[LinePanel], path: &Path) -> Result<()> {
    let draw = || -> Result<()> {
        let width = 800.max(550 * panels.len() as u32);
        let root = BitMapBackend::new(path, (width, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            let points = || panel.series.iter().flat_map(|(_, pts)| pts.iter());
            let (x0, x1) = points().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.0), hi.max(p.0))
            });
            // One x value (a one-epoch training): a unit range around it, not [0, 1].
            let (x0, x1) = match (x0 < x1, x0.is_finite()) {
                (true, _) => (x0, x1),
                (false, true) => (x0 - 0.5, x0 + 0.5),
                (false, false) => (0.0, 1.0),
            };
            let top = panel.y_max.unwrap_or_else(|| {
                points()
                    .map(|p| p.1 + p.2)
                    .filter(|v| v.is_finite())
                    .fold(1e-3, f64::max)
                    * 1.1
            });
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 16))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(55)
                .build_cartesian_2d(x0..x1, 0.0..top)?;
            chart
                .configure_mesh()
                .x_desc(panel.x_desc.as_str())
                .y_desc(panel.y_desc.as_str())
                .draw()?;
            for (i, (label, pts)) in panel.series.iter().enumerate() {
                let c = Palette99::pick(i).to_rgba();
                if pts.iter().any(|p| p.2 > 0.0) {
                    let mut band: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1 + p.2)).collect();
                    band.extend(pts.iter().rev().map(|p| (p.0, (p.1 - p.2).max(0.0))));
                    chart.draw_series(std::iter::once(Polygon::new(band, c.mix(0.15).filled())))?;
                }
                chart
                    .draw_series(LineSeries::new(
                        pts.iter().map(|p| (p.0, p.1)),
                        c.stroke_width(2),
                    ))?
                    .label(label.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                    });
                // Few points (epochs): each one marked, so a single point shows too.
                if pts.len() <= 20 {
                    chart
                        .draw_series(pts.iter().map(|p| Circle::new((p.0, p.1), 3, c.filled())))?;
                }
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
        }
        root.present()?;
        Ok(())
    };
    draw().with_context(|| format!("cannot draw PNG {}", path.display()))
}

/// Box plots of groups of values (label, values), empty groups left out.
pub fn write_boxplot_png(
    title: &str,
    y_desc: &str,
    groups: &[(String, Vec<f32>)],
    path: &Path,
) -> Result<()> {
    let draw = || -> Result<()> {
        let root =
            BitMapBackend::new(path, (160 * groups.len().max(3) as u32, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let labels: Vec<String> = groups.iter().map(|(l, _)| l.clone()).collect();
        let top = groups
            .iter()
            .flat_map(|(_, v)| v)
            .cloned()
            .fold(1.0f32, f32::max)
            * 1.05;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(60)
            .y_label_area_size(60)
            .build_cartesian_2d(labels.as_slice().into_segmented(), 0.0f32..top)?;
        chart
            .configure_mesh()
            .y_desc(y_desc)
            .x_label_style(("sans-serif", 11))
            .draw()?;
        chart.draw_series(groups.iter().filter(|(_, v)| !v.is_empty()).map(|(l, v)| {
            Boxplot::new_vertical(SegmentValue::CenterOf(l), &Quartiles::new(v)).width(30)
        }))?;
        root.present()?;
        Ok(())
    };
    draw().with_context(|| format!("cannot draw PNG {}", path.display()))
}
