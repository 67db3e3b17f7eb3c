//! Procedural terrains for legged locomotion as height grids: a grid of sub-terrain tiles
//! (rows = difficulty, columns = kinds) in the layout of legged_gym's generator, or one tile of
//! one exact kind for evaluation. Knows nothing of MuJoCo or robots; `afrl-sim` turns a
//! [`Terrain`] into a MuJoCo heightfield.

pub mod boxes;
pub mod solid;
pub mod spec;
mod tiles;

pub use spec::{SpecError, TerrainSpec, TileKind};
use serde::{Deserialize, Serialize};

/// One column of the training grid: a kind whose parameter grows linearly with the row.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridColumn {
    /// `flat`, `stairs`, `stairs-down`, `straight-stairs`, `slope`, `incline`, `random`, `obstacles`.
    pub kind: String,
    /// Parameter at the easiest and at the hardest row.
    pub range: [f64; 2],
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainConfig {
    /// Side of one square tile (m).
    pub tile_size: f64,
    /// Distance between height samples (m).
    pub horizontal_scale: f64,
    /// Flat margin around the whole grid (m).
    pub border: f64,
    /// Difficulty rows of the grid.
    pub num_rows: usize,
    pub columns: Vec<GridColumn>,
    /// Width of one stair tread (m).
    pub step_width: f64,
    /// Flat platform in the middle of pyramid tiles, and at the start of straight stairs (m).
    pub platform_size: f64,
    /// Correlation length of the random fields of rough slopes and random tiles (m).
    pub roughness_length: f64,
    /// Sliding friction of the ground (the paper: 1.0).
    pub friction: f64,
    pub seed: u64,
}

impl Default for TerrainConfig {
    fn default() -> Self {
        let col = |k: &str, lo: f64, hi: f64| GridColumn { kind: k.into(), range: [lo, hi] };
        Self {
            tile_size: 8.0,
            horizontal_scale: 0.05,
            border: 4.0,
            num_rows: 10,
            // The paper's two terrain families (5.2): stairs 0.05-0.20 m, rough slopes 0.1-0.5 m.
            columns: vec![
                col("stairs", 0.05, 0.20),
                col("stairs-down", 0.05, 0.20),
                col("slope", 0.1, 0.5),
                col("flat", 0.0, 0.0),
            ],
            step_width: 0.31,
            platform_size: 3.0,
            roughness_length: 0.2,
            friction: 1.0,
            seed: 0,
        }
    }
}

/// An out-of-range generator value; keys are relative to the generator table (the env adds
/// `terrain.generator`).
pub use afrl_validate::ConfigError as TerrainConfigError;

impl TerrainConfig {
    pub fn validate(&self) -> Result<(), TerrainConfigError> {
        use afrl_validate::{non_negative, positive, require};
        positive("tile_size", self.tile_size)?;
        positive("horizontal_scale", self.horizontal_scale)?;
        positive("step_width", self.step_width)?;
        positive("roughness_length", self.roughness_length)?;
        require(self.horizontal_scale <= self.tile_size / 4.0, "horizontal_scale", self.horizontal_scale, "must be at most a quarter of tile_size")?;
        non_negative("border", self.border)?;
        require(self.platform_size.is_finite() && self.platform_size >= 0.0 && self.platform_size < self.tile_size, "platform_size", self.platform_size, "must be in [0, tile_size)")?;
        non_negative("friction", self.friction)?;
        require((1..=100).contains(&self.num_rows), "num_rows", self.num_rows, "must be in 1..=100")?;
        require(!self.columns.is_empty(), "columns", "[]", "needs at least one column")?;
        for (i, c) in self.columns.iter().enumerate() {
            for v in c.range {
                let spec = if c.kind == "flat" { "flat".to_string() } else { format!("{}:{}", c.kind, v) };
                if let Err(e) = spec.parse::<TerrainSpec>() {
                    return Err(TerrainConfigError::new(&format!("columns[{i}]"), format!("{} {:?}", c.kind, c.range), e.reason));
                }
            }
        }
        Ok(())
    }

    /// The kind of tile (row, column) of the grid.
    pub fn grid_kind(&self, row: usize, col: usize) -> TileKind {
        let c = &self.columns[col];
        let t = if self.num_rows > 1 { row as f64 / (self.num_rows - 1) as f64 } else { 0.0 };
        let v = c.range[0] + (c.range[1] - c.range[0]) * t;
        if c.kind == "flat" {
            return TileKind::Flat;
        }
        match format!("{}:{}", c.kind, v).parse::<TerrainSpec>() {
            Ok(TerrainSpec::Single(k)) => k,
            _ => TileKind::Flat, // rejected by validate()
        }
    }
}

/// One tile of a terrain, with what was asked for and what the generated heights measure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Tile {
    pub row: usize,
    pub col: usize,
    #[serde(serialize_with = "kind_name")]
    pub kind: TileKind,
    /// The tile as a spec string, e.g. `stairs:0.15`.
    pub spec: String,
    /// The step height / height variation / grade / obstacle height asked for.
    pub requested: f64,
    /// The same quantity measured back from the heights.
    pub measured: f64,
    /// Stairs only: measured tread width (m).
    pub tread_m: Option<f64>,
    /// Where robots of this tile spawn (world x, y, ground height).
    pub spawn: [f64; 3],
    /// World bounds of the tile: x0, y0, x1, y1.
    pub bounds: [f64; 4],
}

fn kind_name<S: serde::Serializer>(k: &TileKind, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(k.name())
}

/// Heights on a regular grid of samples `x = x0 + i·h`, `y = y0 + j·h`, stored row-major in y:
/// `heights[j * nx + i]`.
#[derive(Clone, Debug)]
pub struct Terrain {
    pub nx: usize,
    pub ny: usize,
    pub h: f64,
    pub x0: f64,
    pub y0: f64,
    pub heights: Vec<f32>,
    pub tiles: Vec<Tile>,
    pub rows: usize,
    pub cols: usize,
    pub friction: f64,
    /// Seconds it took to generate (reported by `afrl terrain`).
    pub build_seconds: f64,
}

impl Terrain {
    /// Builds the terrain of a spec (`None` for `plane`, which needs no heightfield).
    pub fn from_spec(spec: &TerrainSpec, cfg: &TerrainConfig) -> Result<Option<Self>, TerrainConfigError> {
        cfg.validate()?;
        Ok(match spec {
            TerrainSpec::Plane => None,
            TerrainSpec::Single(k) => Some(Self::build(cfg, 1, 1, &|_, _| *k)),
            TerrainSpec::Grid => Some(Self::build(cfg, cfg.num_rows, cfg.columns.len(), &|r, c| cfg.grid_kind(r, c))),
        })
    }

    fn build(cfg: &TerrainConfig, rows: usize, cols: usize, kind: &dyn Fn(usize, usize) -> TileKind) -> Self {
        let t0 = std::time::Instant::now();
        let h = cfg.horizontal_scale;
        let n = (cfg.tile_size / h).round() as usize;
        let b = (cfg.border / h).round() as usize;
        let (nx, ny) = (2 * b + rows * n + 1, 2 * b + cols * n + 1);
        let (x0, y0) = (-(b as f64) * h, -(b as f64) * h);
        let mut heights = vec![0.0f32; nx * ny];
        let mut tiles = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                let k = kind(r, c);
                let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(cfg.seed ^ ((r as u64) << 32) ^ (c as u64 + 1));
                let local = tiles::generate(k, n, h, cfg, &mut rng);
                let (i0, j0) = (b + r * n, b + c * n);
                for j in 0..n {
                    for i in 0..n {
                        heights[(j0 + j) * nx + i0 + i] = local.heights[j * n + i];
                    }
                }
                let ts = n as f64 * h;
                let (bx, by) = (r as f64 * ts, c as f64 * ts);
                let (sx, sy) = (bx + local.spawn[0], by + local.spawn[1]);
                tiles.push(Tile {
                    row: r,
                    col: c,
                    kind: k,
                    spec: k.to_string(),
                    requested: k.parameter(),
                    measured: local.measured,
                    tread_m: local.tread,
                    spawn: [sx, sy, 0.0],
                    bounds: [bx, by, bx + ts, by + ts],
                });
            }
        }
        let mut t = Self { nx, ny, h, x0, y0, heights, tiles, rows, cols, friction: cfg.friction, build_seconds: t0.elapsed().as_secs_f64() };
        for k in 0..t.tiles.len() {
            let [x, y, _] = t.tiles[k].spawn;
            t.tiles[k].spawn[2] = t.spawn_ground(x, y);
        }
        t
    }

    /// Ground height under (x, y) the way legged_gym measures it: the lowest of the nearest
    /// sample and its +x and +y neighbours (so a point on a stair edge reads the lower step).
    /// `None` outside the terrain.
    /// The ground a robot spawned at (x, y) stands on: the highest of the heights at x, y and
    /// 0.5 m around them (a 3 x 3 pattern), so no foot starts inside a step. The one spawn rule:
    /// the env's resets and the tiles' `spawn` use it. Outside the terrain: its lowest height.
    pub fn spawn_ground(&self, x: f64, y: f64) -> f64 {
        let at = |x: f64, y: f64| self.height_at(x, y).unwrap_or_else(|| self.min_max().0 as f64);
        [-0.5, 0.0, 0.5].iter().flat_map(|&ox| [-0.5, 0.0, 0.5].map(|oy| at(x + ox, y + oy))).fold(f64::MIN, f64::max)
    }

    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        let fi = (x - self.x0) / self.h;
        let fj = (y - self.y0) / self.h;
        if !(fi >= 0.0 && fj >= 0.0) {
            return None;
        }
        let (i, j) = (fi.floor() as usize, fj.floor() as usize);
        if i + 1 >= self.nx || j + 1 >= self.ny {
            return None;
        }
        let at = |i: usize, j: usize| self.heights[j * self.nx + i];
        Some(at(i, j).min(at(i + 1, j)).min(at(i, j + 1)) as f64)
    }

    /// World extent of the samples: x0, y0, x1, y1.
    pub fn bounds(&self) -> [f64; 4] {
        [self.x0, self.y0, self.x0 + (self.nx - 1) as f64 * self.h, self.y0 + (self.ny - 1) as f64 * self.h]
    }

    pub fn tile(&self, row: usize, col: usize) -> &Tile {
        &self.tiles[row * self.cols + col]
    }

    /// The tile under (x, y), or None on the border and outside the terrain. Tile (r, c) covers
    /// [r ts, (r + 1) ts) x [c ts, (c + 1) ts).
    pub fn tile_at(&self, x: f64, y: f64) -> Option<&Tile> {
        let b = self.tile(0, 0).bounds;
        let ts = b[2] - b[0];
        let (r, c) = ((x / ts).floor(), (y / ts).floor());
        if r < 0.0 || c < 0.0 || r as usize >= self.rows || c as usize >= self.cols {
            return None;
        }
        Some(self.tile(r as usize, c as usize))
    }

    pub fn min_max(&self) -> (f32, f32) {
        self.heights.iter().fold((f32::MAX, f32::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)))
    }

    /// Bytes held by the height samples.
    pub fn memory_bytes(&self) -> usize {
        self.heights.len() * std::mem::size_of::<f32>()
    }
}
