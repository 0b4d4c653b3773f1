//! PNG pictures with plotters (bitmap backend; text from the committed DejaVu Sans, so no
//! system font or fontconfig is needed).
//!
//! - Maps of a particle field rendered by SPH interpolation onto the pixel grid, as SPLASH
//!   does: each pixel gets sum_b (m_b/rho_b) f_b W(|r - r_b|, h_b) with the M4 kernel; 2D
//!   data with the 2D kernel, 3D data as a slice through the mid-plane in z with the 3D
//!   kernel. Periodic boxes wrap. Density, |B| and log10 h|div B|/|B|, with a viridis colour
//!   bar, axis labels and the time.
//! - 1D data: the profiles rho(x) and B_y(x), one point per particle.
//! - Diagnostics over time: the energies, and mean and maximum h|div B|/|B| on a log axis.
use crate::derivs::Domain;
use crate::diagnostics::{div_b_error, Diagnostics};
use crate::kernels::M4;
use crate::particles::Particles;
use crate::rt::Kernel;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// DejaVu Sans (Bitstream Vera licence: solver/assets/DejaVuSans-LICENSE.txt).
static FONT_TTF: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const FONT: &str = "sans-serif";

fn font() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        register_font(FONT, FontStyle::Normal, FONT_TTF)
            .map_err(|_| "the committed font is not a valid TTF".to_string())
    })
    .clone()
}

fn err<E: std::fmt::Debug>(path: &Path) -> impl Fn(E) -> String + '_ {
    move |e| format!("cannot draw {}: {e:?}", path.display())
}

// ------------------------------------------------------------------------------------------
// colour map

/// Matplotlib's viridis, as a degree-6 polynomial fit per channel (within about 1% of the
/// table); t in [0, 1].
pub fn viridis(t: f64) -> RGBColor {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    const C: [[f64; 3]; 7] = [
        [
            0.277_727_327_223_417_7,
            0.005_407_344_544_966_578,
            0.334_099_805_335_306_1,
        ],
        [0.105_093_043_108_577_4, 1.404_613_529_898_575, 1.384_590_162_594_685],
        [
            -0.330_861_828_725_556_3,
            0.214_847_559_468_213,
            0.095_095_163_028_236_59,
        ],
        [-4.634_230_498_983_486, -5.799_100_973_351_585, -19.332_440_956_279_87],
        [6.228_269_936_347_081, 14.179_933_366_805_09, 56.690_552_600_681_05],
        [4.776_384_997_670_288, -13.745_145_377_746_01, -65.353_032_633_372_34],
        [-5.435_455_855_934_631, 4.645_852_612_178_535, 26.312_435_249_583_2],
    ];
    let mut rgb = [0.0; 3];
    for (k, c) in rgb.iter_mut().enumerate() {
        let mut v = C[6][k];
        for i in (0..6).rev() {
            v = v * t + C[i][k];
        }
        *c = (v.clamp(0.0, 1.0) * 255.0).round();
    }
    RGBColor(rgb[0] as u8, rgb[1] as u8, rgb[2] as u8)
}

// ------------------------------------------------------------------------------------------
// SPH interpolation onto a pixel grid

/// A field on a pixel grid over [x0, x1] x [y0, y1]; `data[j * nx + i]` is the pixel centred
/// at (x0 + (i + 1/2) dx, y0 + (j + 1/2) dy), so row 0 is the bottom.
#[derive(Clone, Debug)]
pub struct Grid {
    pub nx: usize,
    pub ny: usize,
    pub x: [f64; 2],
    pub y: [f64; 2],
    pub data: Vec<f64>,
}

/// The x-y extent a picture shows: the box where it has one, else the particles' extent.
pub fn extent(p: &Particles, domain: &Domain) -> ([f64; 2], [f64; 2]) {
    let mut ext = [[domain.lo[0], domain.hi[0]], [domain.lo[1], domain.hi[1]]];
    for (k, e) in ext.iter_mut().enumerate() {
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must take this branch: the negated comparison is true for it
        if !(e[1] > e[0]) || !e[0].is_finite() || !e[1].is_finite() {
            let lo = p.x.iter().map(|x| x[k]).fold(f64::INFINITY, f64::min);
            let hi = p.x.iter().map(|x| x[k]).fold(f64::NEG_INFINITY, f64::max);
            *e = if hi > lo { [lo, hi] } else { [lo - 0.5, lo + 0.5] };
        }
    }
    (ext[0], ext[1])
}

/// SPLASH-style rendering of `f` (one value per particle) onto an nx x ny grid over the
/// extent: pixel value sum_b m_b/rho_b f_b W(|r_pixel - r_b|, h_b) with the M4 kernel. In 2D
/// the 2D kernel; in 3D a slice at z = `z` with the 3D kernel. Periodic axes wrap.
pub fn render_field(p: &Particles, dim: usize, domain: &Domain, f: &[f64], nx: usize, ny: usize, z: f64) -> Grid {
    let (ex, ey) = extent(p, domain);
    let mut g = Grid {
        nx,
        ny,
        x: ex,
        y: ey,
        data: vec![0.0; nx * ny],
    };
    if nx == 0 || ny == 0 {
        return g;
    }
    let dx = (ex[1] - ex[0]) / nx as f64;
    let dy = (ey[1] - ey[0]) / ny as f64;
    let per = domain.bnd.period;
    let rk = M4::RADIUS;
    let kd = if dim >= 3 { 3 } else { 2 };
    let norm = M4::norm(kd);
    for b in 0..p.len() {
        let (h, rho, m) = (p.h[b], p.rho[b], p.m[b]);
        if !(h > 0.0 && rho > 0.0 && h.is_finite() && f[b].is_finite()) {
            continue;
        }
        let w0 = m / rho * f[b] * norm / h.powi(kd as i32);
        let r2max = (rk * h) * (rk * h);
        // the distance to the slice (3D), by minimum image on a periodic z
        let dz2 = if kd == 3 {
            let mut dz = z - p.x[b][2];
            if per[2] > 0.0 {
                dz -= per[2] * (dz / per[2]).round();
            }
            if dz * dz >= r2max {
                continue;
            }
            dz * dz
        } else {
            0.0
        };
        // periodic images that reach into the picture
        let shifts = |k: usize, c: f64, e: [f64; 2]| -> Vec<f64> {
            let mut s = vec![0.0];
            if per[k] > 0.0 {
                if c - rk * h < e[0] {
                    s.push(per[k]);
                }
                if c + rk * h > e[1] {
                    s.push(-per[k]);
                }
            }
            s
        };
        let (xb, yb) = (p.x[b][0], p.x[b][1]);
        for sx in shifts(0, xb, ex) {
            for sy in shifts(1, yb, ey) {
                let (cx, cy) = (xb + sx, yb + sy);
                let i0 = (((cx - rk * h - ex[0]) / dx).floor().max(0.0)) as usize;
                let i1 = (((cx + rk * h - ex[0]) / dx).ceil().min(nx as f64)) as usize;
                let j0 = (((cy - rk * h - ey[0]) / dy).floor().max(0.0)) as usize;
                let j1 = (((cy + rk * h - ey[0]) / dy).ceil().min(ny as f64)) as usize;
                for j in j0..j1 {
                    let py = ey[0] + (j as f64 + 0.5) * dy - cy;
                    let row = &mut g.data[j * nx..(j + 1) * nx];
                    for (i, v) in row.iter_mut().enumerate().take(i1).skip(i0) {
                        let px = ex[0] + (i as f64 + 0.5) * dx - cx;
                        let r2 = px * px + py * py + dz2;
                        if r2 < r2max {
                            *v += w0 * M4::w_dw(r2.sqrt() / h, kd).0;
                        }
                    }
                }
            }
        }
    }
    g
}

// ------------------------------------------------------------------------------------------
// maps

/// The plot area in pixels for an extent, at most 620 wide and 620 tall.
fn map_size(ex: [f64; 2], ey: [f64; 2]) -> (u32, u32) {
    let ar = (ey[1] - ey[0]) / (ex[1] - ex[0]);
    let (mut w, mut h) = (620.0, 620.0 * ar);
    if h > 620.0 {
        h = 620.0;
        w = 620.0 / ar;
    }
    (w.max(120.0) as u32, h.max(120.0) as u32)
}

/// How a map's colour scale runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scale {
    Linear,
    /// log10 of the interpolated value, over at most this many decades below the maximum
    Log10 {
        decades: f64,
    },
}

/// A map of particle field `f` (see `render_field`) written as a PNG.
#[allow(clippy::too_many_arguments)]
pub fn map_png(
    path: &Path,
    p: &Particles,
    dim: usize,
    domain: &Domain,
    f: &[f64],
    scale: Scale,
    title: &str,
    bar_label: &str,
) -> Result<(), String> {
    font()?;
    let e = err(path);
    let (ex, ey) = extent(p, domain);
    let (pw, ph) = map_size(ex, ey);
    let (left, right, top, bottom) = (78u32, 170u32, 58u32, 64u32);
    let (w, h) = (pw + left + right, ph + top + bottom);
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let z_mid = 0.5 * (domain.lo[2] + domain.hi[2]);
    let mut g = render_field(p, dim, domain, f, pw as usize, ph as usize, z_mid);
    if let Scale::Log10 { .. } = scale {
        g.data
            .iter_mut()
            .for_each(|v| *v = if *v > 0.0 { v.log10() } else { f64::NAN });
    }
    let finite = g.data.iter().copied().filter(|v| v.is_finite());
    let mut vmax = finite.clone().fold(f64::NEG_INFINITY, f64::max);
    let mut vmin = finite.fold(f64::INFINITY, f64::min);
    if let Scale::Log10 { decades } = scale {
        vmin = vmin.max(vmax - decades);
    }
    if !(vmax.is_finite() && vmin.is_finite()) {
        (vmin, vmax) = (0.0, 1.0);
    }
    if vmax - vmin <= 1e-12 * vmax.abs().max(1e-300) {
        let d = if vmax != 0.0 { 0.01 * vmax.abs() } else { 1.0 };
        (vmin, vmax) = (vmin - d, vmax + d);
    }

    let title_style = (FONT, 24).into_font().color(&BLACK);
    root.draw_text(title, &title_style, (left as i32, 16)).map_err(&e)?;
    let (map_area, bar_area) = root.split_horizontally(left + pw + 40);
    let mut chart = ChartBuilder::on(&map_area)
        .margin_top(top)
        .margin_bottom(0)
        .margin_right(40)
        .x_label_area_size(bottom)
        .y_label_area_size(left)
        .build_cartesian_2d(ex[0]..ex[1], ey[0]..ey[1])
        .map_err(&e)?;
    let fx = axis_labeller(ex, 6);
    let fy = axis_labeller(ey, 6);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x")
        .y_desc("y")
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style((FONT, 18))
        .axis_desc_style((FONT, 22))
        .axis_style(BLACK.stroke_width(1))
        .draw()
        .map_err(&e)?;
    // the pixels
    let area = chart.plotting_area().strip_coord_spec();
    let (aw, ah) = area.dim_in_pixel();
    let (gw, gh) = (g.nx as u32, g.ny as u32);
    for py in 0..ah.min(gh) {
        let j = gh - 1 - py; // row 0 of the grid is the bottom
        for px in 0..aw.min(gw) {
            let v = g.data[j as usize * g.nx + px as usize];
            let t = if v.is_finite() { (v - vmin) / (vmax - vmin) } else { 0.0 };
            area.draw_pixel((px as i32, py as i32), &viridis(t)).map_err(&e)?;
        }
    }
    // frame on top of the pixels
    area.draw(&Rectangle::new(
        [(0, 0), (aw as i32 - 1, ah as i32 - 1)],
        BLACK.stroke_width(1),
    ))
    .map_err(&e)?;

    // colour bar
    let bar = ChartBuilder::on(&bar_area)
        .margin_top(top)
        .margin_bottom(bottom)
        .margin_left(0)
        .margin_right(100)
        .right_y_label_area_size(0)
        .y_label_area_size(0)
        .build_cartesian_2d(0.0..1.0, vmin..vmax)
        .map_err(&e)?;
    let span = vmax - vmin;

    let bar_px = bar.plotting_area().strip_coord_spec();
    let (bw, bh) = bar_px.dim_in_pixel();
    let bw = bw.min(28);
    for py in 0..bh {
        let t = 1.0 - (py as f64 + 0.5) / bh as f64;
        let c = viridis(t);
        for px in 0..bw {
            bar_px.draw_pixel((px as i32, py as i32), &c).map_err(&e)?;
        }
    }
    bar_px
        .draw(&Rectangle::new(
            [(0, 0), (bw as i32 - 1, bh as i32 - 1)],
            BLACK.stroke_width(1),
        ))
        .map_err(&e)?;
    // ticks and labels of the bar, at the mesh's round values
    let (ticks, step) = round_ticks(vmin, vmax, 6);
    let lab = (FONT, 18).into_font().color(&BLACK);
    for v in ticks {
        let y = ((vmax - v) / span * bh as f64).round() as i32;
        bar_px
            .draw(&PathElement::new(vec![(bw as i32 - 6, y), (bw as i32 - 1, y)], BLACK))
            .map_err(&e)?;
        bar_px
            .draw_text(
                &tick_label(v, step),
                &lab.clone().pos(text_anchor_left_center()),
                (bw as i32 + 6, y),
            )
            .map_err(&e)?;
    }
    drop(bar);
    let bl = (FONT, 22).into_font().color(&BLACK);
    let (bx, by) = bar_area.get_base_pixel();
    root.draw_text(bar_label, &bl, (bx, by + top as i32 - 32)).map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(())
}

fn text_anchor_left_center() -> plotters::style::text_anchor::Pos {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    Pos::new(HPos::Left, VPos::Center)
}

/// A tick label with as many decimals as the tick step needs.
fn tick_label(v: f64, step: f64) -> String {
    let a = v.abs();
    if a != 0.0 && (a >= 1e5 || (a < 1e-3 && step < 1e-3)) {
        return format!("{v:.1e}");
    }
    let dec = (0..=6)
        .find(|d| {
            let s = step * 10f64.powi(*d);
            (s - s.round()).abs() < 1e-6 * s.max(1.0)
        })
        .unwrap_or(6) as usize;
    format!("{v:.dec$}").replace('-', "−")
}

/// Round tick values between lo and hi (about n of them), and their step.
fn round_ticks(lo: f64, hi: f64, n: usize) -> (Vec<f64>, f64) {
    let span = hi - lo;
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must take this branch: the negated comparison is true for it
    if !(span > 0.0) {
        return (vec![lo], 1.0);
    }
    let raw = span / n as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|s| s * mag)
        .find(|s| span / s <= n as f64)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() * step;
    let ticks = (0..=n + 1)
        .map(|i| first + i as f64 * step)
        .filter(|v| *v <= hi + 1e-9 * span)
        .map(|v| if v.abs() < 1e-12 * span { 0.0 } else { v })
        .collect();
    (ticks, step)
}

fn time_text(t: f64) -> String {
    format!("t = {t:.3}")
}

fn slice_text(dim: usize, domain: &Domain) -> String {
    if dim >= 3 {
        format!(", slice z = {:.3}", 0.5 * (domain.lo[2] + domain.hi[2]))
    } else {
        String::new()
    }
}

/// The density map.
pub fn density_map(path: &Path, p: &Particles, dim: usize, domain: &Domain, t: f64) -> Result<(), String> {
    map_png(
        path,
        p,
        dim,
        domain,
        &p.rho,
        Scale::Linear,
        &format!("Density ρ,  {}{}", time_text(t), slice_text(dim, domain)),
        "ρ",
    )
}

/// |B| of every particle, B = rho (B/rho).
pub fn b_magnitude(p: &Particles) -> Vec<f64> {
    (0..p.len())
        .map(|a| {
            let b = p.bevol[a];
            p.rho[a] * (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt()
        })
        .collect()
}

/// The map of |B|.
pub fn magnetic_field_map(path: &Path, p: &Particles, dim: usize, domain: &Domain, t: f64) -> Result<(), String> {
    map_png(
        path,
        p,
        dim,
        domain,
        &b_magnitude(p),
        Scale::Linear,
        &format!("Magnetic field |B|,  {}{}", time_text(t), slice_text(dim, domain)),
        "|B|",
    )
}

/// The map of log10 h|div B|/|B| (four decades below its maximum).
pub fn div_b_error_map(path: &Path, p: &Particles, dim: usize, domain: &Domain, t: f64) -> Result<(), String> {
    let f: Vec<f64> = (0..p.len()).map(|a| div_b_error(p, a)).collect();
    map_png(
        path,
        p,
        dim,
        domain,
        &f,
        Scale::Log10 { decades: 4.0 },
        &format!(
            "Divergence error ε = h|∇·B|/|B|,  {}{}",
            time_text(t),
            slice_text(dim, domain)
        ),
        "log₁₀ ε",
    )
}

// ------------------------------------------------------------------------------------------
// line plots

/// Okabe-Ito colours (distinguishable with colour-blindness).
const LINE_COLOURS: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(0, 0, 0),
    RGBColor(230, 159, 0),
];

struct Series<'a> {
    name: &'a str,
    points: Vec<(f64, f64)>,
    colour: RGBColor,
    dots: bool,
}

#[allow(clippy::too_many_arguments)]
fn line_plot(
    area: &DrawingArea<BitMapBackend, Shift>,
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    xr: [f64; 2],
    yr: [f64; 2],
    log: [bool; 2],
    series: &[Series],
    legend: bool,
    notes: &[(f64, f64, String)],
) -> Result<(), String> {
    let e = err(path);
    let [log_x, log_y] = log;
    let (xr, yr) = (pad(xr, log_x), pad(yr, log_y));
    area.draw_text(title, &(FONT, 24).into_font().color(&BLACK), (84, 14))
        .map_err(&e)?;
    let mut cb = ChartBuilder::on(area);
    // the legend's width from its longest label (about 10 px a character at this size)
    let longest = series.iter().map(|s| s.name.chars().count()).max().unwrap_or(0) as i32;
    let legend_w = if legend { 60 + 10 * longest } else { 0 };
    cb.margin_top(64)
        .margin_right(30 + legend_w)
        .x_label_area_size(60)
        .y_label_area_size(84);
    let (nxl, nyl) = (7, 7);
    let fx = axis_labeller(xr, nxl);
    let fy = axis_labeller(yr, nyl);
    let fylog = |v: &f64| {
        let l = v.log10();
        if (l - l.round()).abs() < 1e-6 {
            superscript(l.round() as i32)
        } else {
            String::new()
        }
    };
    macro_rules! finish {
        ($chart:expr) => {{
            let mut chart = $chart;
            {
                let mut mesh = chart.configure_mesh();
                mesh.x_desc(xlabel)
                    .x_labels(nxl)
                    .y_labels(nyl)
                    .label_style((FONT, 18))
                    .axis_desc_style((FONT, 22))
                    .bold_line_style(RGBColor(225, 225, 225).stroke_width(1))
                    .light_line_style(WHITE)
                    .axis_style(BLACK.stroke_width(1));
                if log_y {
                    mesh.y_label_formatter(&fylog);
                } else {
                    mesh.y_label_formatter(&fy);
                }
                if log_x {
                    mesh.x_label_formatter(&fylog);
                } else {
                    mesh.x_label_formatter(&fx);
                }
                mesh.draw().map_err(&e)?;
            }
            let note_font = (FONT, 15).into_font().color(&RGBColor(60, 60, 60));
            for (x, y, text) in notes {
                chart
                    .draw_series(std::iter::once(Text::new(text.clone(), (*x, *y), note_font.clone())))
                    .map_err(&e)?;
            }
            for s in series {
                let c = s.colour;
                if s.dots {
                    chart
                        .draw_series(s.points.iter().map(|&(x, y)| Circle::new((x, y), 2, c.filled())))
                        .map_err(&e)?;
                } else {
                    chart
                        .draw_series(LineSeries::new(s.points.iter().copied(), c.stroke_width(2)))
                        .map_err(&e)?;
                    if s.points.len() <= 40 {
                        chart
                            .draw_series(s.points.iter().map(|&(x, y)| Circle::new((x, y), 3, c.filled())))
                            .map_err(&e)?;
                    }
                }
            }
        }};
    }
    match (log_x, log_y) {
        (false, true) => finish!(cb
            .build_cartesian_2d(xr[0]..xr[1], (yr[0]..yr[1]).log_scale())
            .map_err(&e)?),
        (true, true) => finish!(cb
            .build_cartesian_2d((xr[0]..xr[1]).log_scale(), (yr[0]..yr[1]).log_scale())
            .map_err(&e)?),
        (true, false) => finish!(cb
            .build_cartesian_2d((xr[0]..xr[1]).log_scale(), yr[0]..yr[1])
            .map_err(&e)?),
        (false, false) => finish!(cb.build_cartesian_2d(xr[0]..xr[1], yr[0]..yr[1]).map_err(&e)?),
    }
    // the y quantity, written horizontally above the axis (ab_glyph text does not rotate)
    area.draw_text(ylabel, &(FONT, 22).into_font().color(&BLACK), (20, 40))
        .map_err(&e)?;
    // the legend, outside the axes on the right
    if legend {
        let (w, _) = area.dim_in_pixel();
        let x0 = w as i32 - legend_w - 6;
        let font = (FONT, 19).into_font().color(&BLACK);
        for (i, s) in series.iter().enumerate() {
            let y = 84 + 32 * i as i32;
            let c = s.colour;
            if s.dots {
                area.draw(&Circle::new((x0 + 14, y), 4, c.filled())).map_err(&e)?;
            } else {
                area.draw(&PathElement::new(vec![(x0, y), (x0 + 30, y)], c.stroke_width(3)))
                    .map_err(&e)?;
            }
            area.draw_text(s.name, &font.clone().pos(text_anchor_left_center()), (x0 + 40, y))
                .map_err(&e)?;
        }
    }
    Ok(())
}

/// 10 to the power k, with superscript digits.
fn superscript(k: i32) -> String {
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::from("10");
    if k < 0 {
        s.push('⁻');
    }
    for c in k.unsigned_abs().to_string().chars() {
        s.push(SUP[c.to_digit(10).unwrap() as usize]);
    }
    s
}

/// Labels for a linear axis over r with about n ticks: the decimals of the tick step, more
/// only where a value needs them.
fn axis_labeller(r: [f64; 2], n: usize) -> impl Fn(&f64) -> String {
    let span = r[1] - r[0];
    let (_, step) = round_ticks(r[0], r[1], n);
    move |v: &f64| {
        let v = if v.abs() < 1e-9 * span.abs() { 0.0 } else { *v };
        let a = v.abs();
        if a != 0.0 && (a >= 1e5 || (a < 1e-3 && span < 1e-2)) {
            return format!("{v:.1e}");
        }
        let base = tick_label(v, step);
        let dec0 = base.split('.').nth(1).map(|d| d.len()).unwrap_or(0);
        let dec = (dec0..=8)
            .find(|d| {
                let f = 10f64.powi(*d as i32);
                ((v * f).round() / f - v).abs() <= 1e-6 * span.abs()
            })
            .unwrap_or(8);
        format!("{v:.dec$}").replace('-', "−")
    }
}

/// A range with a margin (a log range by factors).
fn pad(r: [f64; 2], log: bool) -> [f64; 2] {
    let (mut lo, mut hi) = (r[0], r[1]);
    if !(lo.is_finite() && hi.is_finite()) {
        return if log { [1e-6, 1.0] } else { [0.0, 1.0] };
    }
    if log {
        lo = lo.max(1e-300);
        hi = hi.max(lo * 10.0);
        let l = (hi / lo).log10();
        [lo / 10f64.powf(0.05 * l + 0.1), hi * 10f64.powf(0.05 * l + 0.1)]
    } else {
        if hi - lo <= 1e-12 * hi.abs().max(lo.abs()).max(1e-300) {
            let d = if hi != 0.0 { 0.05 * hi.abs() } else { 1.0 };
            lo -= d;
            hi += d;
        }
        let d = 0.05 * (hi - lo);
        [lo - d, hi + d]
    }
}

fn range_of<'a>(s: impl Iterator<Item = &'a Series<'a>>, pick: impl Fn(&(f64, f64)) -> f64) -> [f64; 2] {
    let mut r = [f64::INFINITY, f64::NEG_INFINITY];
    for s in s {
        for p in &s.points {
            let v = pick(p);
            if v.is_finite() {
                r[0] = r[0].min(v);
                r[1] = r[1].max(v);
            }
        }
    }
    r
}

/// One curve of a `curves_plot`: a line through its points, or dots.
#[derive(Clone, Debug)]
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub dots: bool,
}

/// Several curves on one set of axes (log axes where asked; points that a log axis cannot
/// show are left out), with a legend and optional text notes at data coordinates.
#[allow(clippy::too_many_arguments)]
pub fn curves_plot(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    log: [bool; 2],
    curves: &[Curve],
    notes: &[(f64, f64, String)],
) -> Result<(), String> {
    font()?;
    let e = err(path);
    let legend = curves.len() > 1 || curves.iter().any(|c| !c.label.is_empty());
    let width = if legend { 1060 } else { 900 };
    let root = BitMapBackend::new(path, (width, 620)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite() && (!log[0] || p.0 > 0.0) && (!log[1] || p.1 > 0.0);
    let series: Vec<Series> = curves
        .iter()
        .enumerate()
        .map(|(i, c)| Series {
            name: &c.label,
            points: c.points.iter().copied().filter(ok).collect(),
            colour: LINE_COLOURS[i % LINE_COLOURS.len()],
            dots: c.dots,
        })
        .collect();
    let xr = range_of(series.iter(), |p| p.0);
    let yr = range_of(series.iter(), |p| p.1);
    line_plot(&root, path, title, xlabel, ylabel, xr, yr, log, &series, legend, notes)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// The energies over time: kinetic, thermal, magnetic, cleaning and total.
pub fn energies_plot(path: &Path, diags: &[Diagnostics]) -> Result<(), String> {
    font()?;
    let e = err(path);
    let root = BitMapBackend::new(path, (900, 620)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let mk = |name, f: fn(&Diagnostics) -> f64, i: usize| Series {
        name,
        points: diags.iter().map(|d| (d.t, f(d))).collect(),
        colour: LINE_COLOURS[i],
        dots: false,
    };
    let mut series = vec![
        mk("kinetic", |d| d.e_kin, 0),
        mk("thermal", |d| d.e_th, 1),
        mk("magnetic", |d| d.e_mag, 2),
        mk("cleaning (ψ)", |d| d.e_psi, 3),
        mk("total", |d| d.e_tot, 4),
    ];
    // leave out what is identically zero (no MHD, no cleaning, isothermal)
    series.retain(|s| s.points.iter().any(|p| p.1 != 0.0));
    let xr = range_of(series.iter(), |p| p.0);
    let mut yr = range_of(series.iter(), |p| p.1);
    yr[0] = yr[0].min(0.0);
    line_plot(
        &root,
        path,
        "Energies",
        "t",
        "E",
        xr,
        yr,
        [false, false],
        &series,
        true,
        &[],
    )?;
    root.present().map_err(&e)?;
    Ok(())
}

/// Mean and maximum h|div B|/|B| over time, on a log axis.
pub fn div_b_plot(path: &Path, diags: &[Diagnostics]) -> Result<(), String> {
    font()?;
    let e = err(path);
    let root = BitMapBackend::new(path, (900, 620)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let pos = |f: fn(&Diagnostics) -> f64| -> Vec<(f64, f64)> {
        diags.iter().filter(|d| f(d) > 0.0).map(|d| (d.t, f(d))).collect()
    };
    let series = vec![
        Series {
            name: "maximum",
            points: pos(|d| d.div_b_max),
            colour: LINE_COLOURS[1],
            dots: false,
        },
        Series {
            name: "mean",
            points: pos(|d| d.div_b_mean),
            colour: LINE_COLOURS[0],
            dots: false,
        },
    ];
    let xr = range_of(series.iter(), |p| p.0);
    let mut yr = range_of(series.iter(), |p| p.1);
    // at most eight decades below the maximum: a lattice starts at round-off (1e-15), which
    // would squeeze the rest; points below the axis are left out
    yr[0] = yr[0].max(yr[1] * 1e-8);
    let mut series = series;
    for s in series.iter_mut() {
        s.points.retain(|p| p.1 >= yr[0]);
    }
    let yr = range_of(series.iter(), |p| p.1);
    line_plot(
        &root,
        path,
        "Divergence error",
        "t",
        "h|∇·B|/|B|",
        xr,
        yr,
        [false, true],
        &series,
        true,
        &[],
    )?;
    root.present().map_err(&e)?;
    Ok(())
}

/// 1D data: rho(x) and B_y(x), one point per particle, in two panels.
pub fn profile_1d(path: &Path, p: &Particles, domain: &Domain, t: f64) -> Result<(), String> {
    font()?;
    let e = err(path);
    let root = BitMapBackend::new(path, (900, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let (top, bottom) = root.split_vertically(500);
    let (ex, _) = extent(p, domain);
    let rho = Series {
        name: "ρ",
        points: (0..p.len()).map(|a| (p.x[a][0], p.rho[a])).collect(),
        colour: LINE_COLOURS[0],
        dots: true,
    };
    let by = Series {
        name: "B_y",
        points: (0..p.len()).map(|a| (p.x[a][0], p.rho[a] * p.bevol[a][1])).collect(),
        colour: LINE_COLOURS[1],
        dots: true,
    };
    let yr = range_of(std::iter::once(&rho), |q| q.1);
    line_plot(
        &top,
        path,
        &format!("Density,  {}", time_text(t)),
        "x",
        "ρ",
        ex,
        yr,
        [false, false],
        std::slice::from_ref(&rho),
        false,
        &[],
    )?;
    let yr = range_of(std::iter::once(&by), |q| q.1);
    line_plot(
        &bottom,
        path,
        &format!("Magnetic field B_y,  {}", time_text(t)),
        "x",
        "B_y",
        ex,
        yr,
        [false, false],
        std::slice::from_ref(&by),
        false,
        &[],
    )?;
    root.present().map_err(&e)?;
    Ok(())
}

// ------------------------------------------------------------------------------------------

/// Every picture of a state and its diagnostics history, into `out_dir`: maps of density,
/// |B| and log10 h|div B|/|B| (2D, or a mid-plane slice in 3D; the magnetic ones only if
/// there is a field), or the profiles in 1D; the energies and the divergence error over time
/// (if there are at least two diagnostics rows). Returns the files written.
pub fn render_all(
    out_dir: &Path,
    p: &Particles,
    dim: usize,
    domain: &Domain,
    t: f64,
    diags: &[Diagnostics],
) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(out_dir).map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    let mut out = Vec::new();
    let mut go = |name: &str, f: &dyn Fn(&Path) -> Result<(), String>| -> Result<(), String> {
        let path = out_dir.join(name);
        f(&path)?;
        out.push(path);
        Ok(())
    };
    let magnetised = p.bevol.iter().any(|b| b.iter().any(|c| *c != 0.0));
    if dim == 1 {
        go("profile.png", &|q| profile_1d(q, p, domain, t))?;
    } else {
        go("density.png", &|q| density_map(q, p, dim, domain, t))?;
        if magnetised {
            go("magnetic_field.png", &|q| magnetic_field_map(q, p, dim, domain, t))?;
            go("div_b_error.png", &|q| div_b_error_map(q, p, dim, domain, t))?;
        }
    }
    if diags.len() >= 2 {
        go("energies.png", &|q| energies_plot(q, diags))?;
        if diags.iter().any(|d| d.div_b_max > 0.0) {
            go("div_b_history.png", &|q| div_b_plot(q, diags))?;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::M4;

    #[test]
    fn viridis_matches_the_table() {
        // matplotlib's _viridis_data at 0, 64, 128, 192, 255
        let table = [
            (0.0, [0.267004, 0.004874, 0.329415]),
            (64.0 / 255.0, [0.229739, 0.322361, 0.545706]),
            (128.0 / 255.0, [0.127568, 0.566949, 0.550556]),
            (192.0 / 255.0, [0.369214, 0.788888, 0.382914]),
            (1.0, [0.993248, 0.906157, 0.143936]),
        ];
        for (t, c) in table {
            let v = viridis(t);
            let got = [v.0, v.1, v.2];
            for k in 0..3 {
                let want = c[k] * 255.0;
                assert!(
                    (got[k] as f64 - want).abs() < 4.0,
                    "viridis({t}) = {got:?}, table {c:?}"
                );
            }
        }
    }

    fn evaluated_orszag_tang(n: usize) -> (Particles, Domain) {
        let s = crate::setups::problems::orszag_tang_2d(n);
        let dom = s.domain.clone();
        let sim = s.start::<M4, 2>().unwrap();
        (sim.into_run().p, dom)
    }

    #[test]
    fn interpolated_density_of_a_uniform_periodic_lattice_is_uniform() {
        let (p, dom) = evaluated_orszag_tang(32);
        let rho0 = 25.0 / (36.0 * std::f64::consts::PI);
        let g = render_field(&p, 2, &dom, &p.rho, 100, 100, 0.0);
        let (lo, hi) = g
            .data
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
        // the edges too: periodic images fill them
        assert!(
            (lo / rho0 - 1.0).abs() < 0.01 && (hi / rho0 - 1.0).abs() < 0.01,
            "{lo} {hi} vs {rho0}"
        );
    }

    #[test]
    fn interpolated_slice_of_a_uniform_3d_lattice_is_uniform() {
        let s = crate::setups::problems::orszag_tang_3d(16);
        let dom = s.domain.clone();
        let sim = s.start::<M4, 3>().unwrap();
        let p = sim.into_run().p;
        let mean = p.rho.iter().sum::<f64>() / p.len() as f64;
        let g = render_field(&p, 3, &dom, &p.rho, 60, 60, 0.5 * (dom.lo[2] + dom.hi[2]));
        for v in &g.data {
            assert!((v / mean - 1.0).abs() < 0.03, "{v} vs {mean}");
        }
    }

    #[test]
    fn render_all_writes_pngs() {
        let dir = std::env::temp_dir().join(format!("spmhd-pictures-{}", std::process::id()));
        let (p, dom) = evaluated_orszag_tang(24);
        let mut diags: Vec<Diagnostics> = Vec::new();
        for i in 0..5 {
            let mut d = crate::diagnostics::compute(&p, &crate::config::Physics::mhd_default(), 0.1 * i as f64);
            d.div_b_mean = 1e-3 * (1.0 + i as f64);
            d.div_b_max = 1e-1 * (1.0 + i as f64);
            diags.push(d);
        }
        let files = render_all(&dir, &p, 2, &dom, 0.4, &diags).unwrap();
        let names: Vec<String> = files
            .iter()
            .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            [
                "density.png",
                "magnetic_field.png",
                "div_b_error.png",
                "energies.png",
                "div_b_history.png"
            ]
        );
        for f in &files {
            let b = std::fs::read(f).unwrap();
            assert!(b.len() > 5000 && b.starts_with(b"\x89PNG\r\n\x1a\n"), "{}", f.display());
        }
        // 1D: the profiles
        let s = crate::setups::problems::brio_wu(100);
        let dom1 = s.domain.clone();
        let sim = s.start::<M4, 1>().unwrap();
        let files = render_all(&dir, &sim.p, 1, &dom1, 0.0, &[]).unwrap();
        assert_eq!(files, vec![dir.join("profile.png")]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn ticks_are_round() {
        let (t, step) = round_ticks(0.0, 1.0, 5);
        let labels: Vec<String> = t.iter().map(|v| tick_label(*v, step)).collect();
        assert_eq!(labels, ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        let (t, step) = round_ticks(-3.7, -0.2, 6);
        assert!(t.len() >= 3 && t.iter().all(|v| (-3.7..=-0.2).contains(v)), "{t:?}");
        assert_eq!(tick_label(t[0], step), "−3");
        let (t, step) = round_ticks(0.12, 0.29, 6);
        assert_eq!(tick_label(t[0], step), "0.15");
        assert_eq!(superscript(-13), "10⁻¹³");
    }
}
