//! Raster pictures written as PNG directly (no chart): height maps of terrains.

use crate::{ramp, PlotError};
use std::path::Path;

/// A grid of heights (m), row-major with `nx` samples per row, `h` metres apart.
pub struct HeightGrid<'a> {
    pub nx: usize,
    pub ny: usize,
    pub h: f64,
    pub heights: &'a [f32],
}

/// Writes 8-bit RGB pixels (rows top to bottom) as a PNG.
pub fn write_rgb(path: &Path, w: usize, h: usize, rgb: &[u8]) -> Result<(), PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError::Draw(format!("writing {}: {e}", path.display()));
    let file = std::io::BufWriter::new(std::fs::File::create(path).map_err(|e| err(&e))?);
    let mut enc = png::Encoder::new(file, w as u32, h as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().map_err(|e| err(&e))?.write_image_data(rgb).map_err(|e| err(&e))?;
    Ok(())
}

/// Left: top view coloured by height with hill shading. Right: an oblique view drawn back to
/// front, one screen column per sample column, with a height buffer for occlusion.
pub fn height_map_png(t: &HeightGrid, path: &Path) -> Result<(), PlotError> {
    let (lo, hi) = t.heights.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    if t.nx == 0 || t.ny == 0 || t.heights.len() != t.nx * t.ny || !(lo <= hi) {
        return Err(PlotError::Empty("height grid without finite samples"));
    }
    let span = ((hi - lo) as f64).max(1e-6);
    let scale = (600.0 / t.nx.max(t.ny) as f64).min(4.0);
    let (mw, mh) = ((t.nx as f64 * scale) as usize, (t.ny as f64 * scale) as usize);
    // Oblique panel below the top view, same width; heights exaggerated 2x.
    let so = mw as f64 / (t.nx as f64 + 0.5 * t.ny as f64);
    let zs = 2.0 * so / t.h;
    let (ow, oh) = (mw, (0.5 * t.ny as f64 * so + span * zs) as usize + 20);
    let (w, h) = (mw, mh + 20 + oh);
    let mut img = vec![255u8; w * h * 3];
    let at = |i: usize, j: usize| t.heights[j.min(t.ny - 1) * t.nx + i.min(t.nx - 1)] as f64;
    let shade = |i: usize, j: usize| {
        let gx = at(i + 1, j) - at(i.saturating_sub(1), j);
        let gy = at(i, j + 1) - at(i, j.saturating_sub(1));
        (1.0 - 0.6 * ((gx - gy) / (2.0 * t.h)).clamp(-1.0, 1.0)).clamp(0.4, 1.3) * 0.8
    };
    let put = |x: usize, y: usize, c: [f64; 3], img: &mut [u8]| {
        if x < w && y < h {
            for k in 0..3 {
                img[(y * w + x) * 3 + k] = (c[k].clamp(0.0, 1.0) * 255.0) as u8;
            }
        }
    };
    // Top view: +x to the right, +y up.
    for py in 0..mh {
        for px in 0..mw {
            let (i, j) = ((px as f64 / scale) as usize, t.ny - 1 - ((py as f64 / scale) as usize).min(t.ny - 1));
            let c = ramp((at(i, j) - lo as f64) / span);
            let s = shade(i, j);
            put(px, py, c.map(|v| v * s), &mut img);
        }
    }
    // Oblique view: screen u = x + y/2, v = ground line - y/2 - z; drawn near to far, each
    // column only above what nearer samples already covered.
    let x0 = 0;
    let base = h as f64 - 10.0;
    let mut ybuf = vec![h as f64; ow];
    for jj in 0..t.ny {
        for i in 0..t.nx {
            let u = (i as f64 + jj as f64 * 0.5) * so;
            let v_top = base - jj as f64 * 0.5 * so - (at(i, jj) - lo as f64) * zs;
            let col = u as usize;
            if col >= ow {
                continue;
            }
            let c = ramp((at(i, jj) - lo as f64) / span).map(|v| v * shade(i, jj));
            let mut y = v_top.max(0.0);
            while y < ybuf[col] && y < base {
                put(x0 + col, y as usize, c, &mut img);
                y += 1.0;
            }
            ybuf[col] = ybuf[col].min(v_top.max(0.0));
        }
    }
    write_rgb(path, w, h, &img)
}
