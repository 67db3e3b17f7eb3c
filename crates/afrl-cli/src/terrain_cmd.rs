//! `afrl terrain`: build a terrain from a spec, report what each tile measures, draw it.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct TerrainArgs {
    /// Terrain spec: flat, stairs:0.15, stairs-down:0.10, straight-stairs:0.12, slope:0.3, incline:0.2, random:0.08, obstacles:0.1, grid.
    #[arg(long)]
    spec: String,
    /// Config file whose [env.terrain.generator] table sets the generator.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Write a PNG: coloured height map (left) and an oblique view (right).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct Report<'a> {
    spec: String,
    tiles: &'a [afrl_terrain::Tile],
    samples: [usize; 2],
    horizontal_scale_m: f64,
    height_range_m: [f32; 2],
    memory_bytes: usize,
    build_seconds: f64,
}

pub fn run(a: TerrainArgs) -> Result<()> {
    let cfg = crate::config_file::env_config(a.config.as_deref())?;
    let spec: afrl_terrain::TerrainSpec = a.spec.parse()?;
    let Some(t) = afrl_terrain::Terrain::from_spec(&spec, &cfg.terrain.generator)? else {
        anyhow::bail!("`plane` is MuJoCo's infinite plane and has no heightfield to report");
    };
    let (lo, hi) = t.min_max();
    let rep = Report {
        spec: spec.to_string(),
        tiles: &t.tiles,
        samples: [t.nx, t.ny],
        horizontal_scale_m: t.h,
        height_range_m: [lo, hi],
        memory_bytes: t.memory_bytes(),
        build_seconds: t.build_seconds,
    };
    if let Some(out) = &a.out {
        afrl_plot::raster::height_map_png(&afrl_plot::raster::HeightGrid { nx: t.nx, ny: t.ny, h: t.h, heights: &t.heights }, out).with_context(|| format!("writing {}", out.display()))?;
    }
    if a.json {
        println!("{}", serde_json::to_string(&rep)?);
    } else {
        println!(
            "{}: {} tiles, {} x {} samples at {} m, heights {:.3}..{:.3} m, {:.1} MB, built in {:.3} s",
            rep.spec,
            t.tiles.len(),
            t.nx,
            t.ny,
            t.h,
            lo,
            hi,
            rep.memory_bytes as f64 / 1e6,
            t.build_seconds
        );
        for tile in &t.tiles {
            println!(
                "  row {:2} col {:2} {:16} requested {:.4} measured {:.4}{}",
                tile.row,
                tile.col,
                tile.kind.to_string(),
                tile.requested,
                tile.measured,
                tile.tread_m.map_or(String::new(), |w| format!(" tread {w:.3} m"))
            );
        }
        if let Some(out) = &a.out {
            println!("wrote {}", out.display());
        }
    }
    Ok(())
}
