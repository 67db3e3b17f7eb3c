//! The ground under the robots: MuJoCo's plane, or a terrain heightfield.
//!
//! A whole training grid (10 x 4 tiles of 8 m at 5 cm) holds millions of samples, and each robot
//! owns its MuJoCo model (for per-robot friction and mass), so no robot carries the whole grid:
//! each carries a square window of it, centred on a grid sample near the robot, and the window is
//! moved along (data rewritten, window moved) when the robot walks toward its edge. Under the
//! robot the window is exactly the global terrain, so contacts are those of the full terrain.
//!
//! The heightfield geom sits on a mocap body and the window moves through `mocap_pos`. An
//! earlier version put the geom on the world body and moved it through `geom_pos`: MuJoCo's
//! mid-phase keeps the world body's bounding volumes where the geom was compiled, so once a
//! robot walked out of that compiled box ([-6, 6]^2 m around the origin for a 12 m window) its
//! contacts were culled and it fell through the ground (issue 8). A mocap body's bounding
//! volumes are recomputed from its pose every step, so a moved window collides everywhere.
//!
//! With `terrain.stairs = "boxes"` the stairs tiles are solid slabs with vertical risers
//! (`afrl_terrain::solid`) instead of heightfield ramps. A robot carries a fixed number of box
//! geoms, each on a mocap body of its own, and places the slabs within `SLAB_REACH` of a grid
//! sample near it on them (unused boxes wait far below the ground); they are placed again when
//! the robot walks `SLAB_RECENTRE` away from that sample. The heightfield under the slabs is
//! lowered to each tile's floor.

use crate::mj;
use afrl_terrain::solid::SolidStairs;
use afrl_terrain::Terrain;
use mujoco_rs::prelude::MjModel;

/// Name of the mocap body that carries a robot's heightfield window.
pub const TERRAIN_BODY: &str = "terrain_window";
/// Name of the plane's geom.
pub const FLOOR: &str = "floor";
/// Geom group of the ground (plane or heightfield) and nothing else, so rays can see only it.
pub const GROUND_GROUP: usize = 2;
/// Prefix of the names of the mocap bodies (and their box geoms) that carry stair slabs.
pub const SLAB_BODY: &str = "stair_slab";
/// Half side of the square around a robot's slab centre whose slabs it carries (m). The robot
/// stays within `SLAB_RECENTRE` of the centre and its feet within 0.6 m of its base, so every
/// slab a foot or knee can touch is there.
pub const SLAB_REACH: f64 = 2.0;
/// Distance along x or y from the slab centre at which a robot's slabs are placed again (m).
pub const SLAB_RECENTRE: f64 = 1.0;

/// How stairs tiles meet the robot's feet.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StairsGeometry {
    /// In the heightfield: each riser is a ramp one sample wide (legged_gym's trimesh
    /// conversion makes steep cells vertical; MuJoCo's heightfield cannot).
    #[default]
    Heightfield,
    /// Solid box slabs with vertical risers, as real stairs and `afrl sim2sim`'s box stairs.
    Boxes,
}

pub struct Ground {
    pub terrain: Option<Terrain>,
    /// Samples per side of a robot's window.
    pub window: usize,
    /// Lowest terrain height; the heightfield geom sits at this z.
    pub zmin: f64,
    /// Height range the normalized heightfield data spans.
    pub elevation: f64,
    /// The stairs as slabs (`StairsGeometry::Boxes` on a terrain with stairs tiles).
    pub slabs: Option<SolidStairs>,
    /// Box geoms each robot carries for the slabs: the most that are ever within reach.
    pub slab_slots: usize,
    /// Size each window's heightfield to the heights inside it (`terrain.tight_window`) instead
    /// of the whole terrain's range.
    pub tight_window: bool,
}

/// Where a robot's window is: the grid sample at its centre.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Window {
    pub ci: usize,
    pub cj: usize,
}

impl Ground {
    pub fn plane() -> Self {
        Self { terrain: None, window: 0, zmin: 0.0, elevation: 0.0, slabs: None, slab_slots: 0, tight_window: false }
    }

    pub fn new(terrain: Terrain, window_size_m: f64, stairs: StairsGeometry) -> Self {
        let half = ((window_size_m / 2.0) / terrain.h).round().max(2.0) as usize;
        let (lo, hi) = terrain.min_max();
        let slabs = match stairs {
            StairsGeometry::Heightfield => None,
            StairsGeometry::Boxes => Some(SolidStairs::new(&terrain)).filter(|s| !s.boxes.is_empty()),
        };
        let slab_slots = slabs.as_ref().map_or(0, |s| s.most_near(&terrain, SLAB_REACH));
        Self { window: 2 * half + 1, zmin: lo as f64, elevation: ((hi - lo) as f64).max(0.01), terrain: Some(terrain), slabs, slab_slots, tight_window: false }
    }

    /// With `tight`, each window's heightfield spans only the heights inside the window. MuJoCo
    /// first tests a geom's bounding sphere against the heightfield's box, from its base to its
    /// top; spanning the whole terrain's range (3 m on the default grid), that box holds every
    /// geom of the robot wherever it stands, and each then costs six support-point evaluations
    /// and a walk over the cells under it.
    pub fn with_tight_window(mut self, tight: bool) -> Self {
        self.tight_window = tight;
        self
    }

    /// The world geom the robot's geoms meet through explicit contact pairs instead of MuJoCo's
    /// broad phase (`model::g1_mjcf_with_ground`): the plane's floor. A terrain's slabs move
    /// with each robot and are found by the broad phase, so on terrain there is none.
    pub fn paired_floor(&self) -> Option<&'static str> {
        self.terrain.is_none().then_some(FLOOR)
    }

    /// MJCF `<asset>` content and world geom for this ground.
    pub fn mjcf(&self, plane_friction: f64) -> (String, String) {
        match &self.terrain {
            // A small checker texture (3 KB per model copy) so pictures show motion over the floor.
            None => (
                r#"<texture name="floor_grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.82" rgb2="0.68 0.68 0.7" width="32" height="32"/><material name="floor_grid" texture="floor_grid" texrepeat="1 1" texuniform="true"/>"#.to_string(),
                format!(r#"<geom name="{FLOOR}" type="plane" size="0 0 0.05" group="{GROUND_GROUP}" friction="{plane_friction} 0.005 0.0001" contype="1" conaffinity="2" priority="0" material="floor_grid"/>"#),
            ),
            Some(t) => {
                let r = (self.window - 1) as f64 * t.h / 2.0;
                let mut world = format!(
                    r#"<body name="{TERRAIN_BODY}" mocap="true" pos="0 0 {z}"><geom name="terrain" type="hfield" hfield="terrain" group="{GROUND_GROUP}" friction="{f} 0.005 0.0001" contype="1" conaffinity="2" priority="0" rgba="0.6 0.65 0.6 1"/></body>"#,
                    z = self.zmin,
                    f = t.friction
                );
                for k in 0..self.slab_slots {
                    world.push_str(&slab_body_mjcf(k, self.parked(k, [0.0, 0.0]), [0.01; 3], t.friction));
                }
                (format!(r#"<hfield name="terrain" nrow="{w}" ncol="{w}" size="{r} {r} {e} 0.1"/>"#, w = self.window, e = self.elevation), world)
            }
        }
    }

    /// Ground height under (x, y); the plane is at 0. Outside the terrain: its lowest height.
    pub fn height(&self, x: f64, y: f64) -> f64 {
        match &self.terrain {
            None => 0.0,
            Some(t) => t.height_at(x, y).unwrap_or(self.zmin),
        }
    }

    /// Whether (x, y) is at least `margin` inside the terrain (always true for the plane).
    pub fn inside(&self, x: f64, y: f64, margin: f64) -> bool {
        match &self.terrain {
            None => true,
            Some(t) => {
                let b = t.bounds();
                x > b[0] + margin && x < b[2] - margin && y > b[1] + margin && y < b[3] - margin
            }
        }
    }

    /// The window centre for a robot at (x, y): the nearest grid sample.
    pub fn window_for(&self, x: f64, y: f64) -> Window {
        match &self.terrain {
            None => Window::default(),
            Some(t) => {
                let ci = ((x - t.x0) / t.h).round().clamp(0.0, (t.nx - 1) as f64) as usize;
                let cj = ((y - t.y0) / t.h).round().clamp(0.0, (t.ny - 1) as f64) as usize;
                Window { ci, cj }
            }
        }
    }

    /// World (x, y) of a window's centre sample; None on the plane.
    pub fn window_centre(&self, w: Window) -> Option<[f64; 2]> {
        let t = self.terrain.as_ref()?;
        Some([t.x0 + w.ci as f64 * t.h, t.y0 + w.cj as f64 * t.h])
    }

    /// True when (x, y) is within `margin` m of the window's edge, so it must move.
    pub fn needs_recentre(&self, w: Window, x: f64, y: f64, margin: f64) -> bool {
        let (Some(t), Some([cx, cy])) = (&self.terrain, self.window_centre(w)) else { return false };
        let half = (self.window - 1) as f64 * t.h / 2.0;
        (x - cx).abs() > half - margin || (y - cy).abs() > half - margin
    }

    /// Writes the window's heights into a robot's model and moves the window's mocap body there
    /// (`place_mocap`).
    /// MuJoCo's heightfield: sample (row r, column c) lies at x = (2c/(ncol-1) - 1) size_x,
    /// y = (2r/(nrow-1) - 1) size_y around the geom, at height pos_z + data * size_z.
    pub fn write_window(&self, data: &mut mj::Data, window: &WindowBody, w: Window) {
        let Some(t) = &self.terrain else { return };
        let model: &mut MjModel = unsafe { data.model_mut() };
        let n = self.window;
        let half = (n / 2) as isize;
        let heights = self.slabs.as_ref().map_or(&t.heights, |s| &s.floor);
        let at = |r: usize, c: usize| {
            let (j, i) = (w.cj as isize - half + r as isize, w.ci as isize - half + c as isize);
            if i >= 0 && j >= 0 && (i as usize) < t.nx && (j as usize) < t.ny {
                heights[j as usize * t.nx + i as usize]
            } else {
                self.zmin as f32
            }
        };
        // The window body's height in f64 as well: a full-range window sits exactly at zmin.
        let (zmin, e, z0) = if self.tight_window {
            let (lo, hi) = (0..n * n).map(|k| at(k / n, k % n)).fold((f32::MAX, f32::MIN), |(a, b), h| (a.min(h), b.max(h)));
            (lo, (hi - lo).max(0.01), lo as f64)
        } else {
            (self.zmin as f32, self.elevation as f32, self.zmin)
        };
        {
            let data = mj::hfield_data_mut(model);
            for r in 0..n {
                for c in 0..n {
                    data[r * n + c] = ((at(r, c) - zmin) / e).clamp(0.0, 1.0);
                }
            }
        }
        if self.tight_window {
            set_hfield_top(model, window, e as f64);
        }
        let [cx, cy] = self.window_centre(w).expect("a terrain has window centres");
        place_mocap(data, window.body, window.mocap, window.geom, [cx, cy, z0]);
    }

    /// Where an unused slab box waits: far below the lowest ground, each at its own depth so
    /// that the broad phase finds no pairs among them.
    fn parked(&self, k: usize, centre: [f64; 2]) -> [f64; 3] {
        [centre[0], centre[1], self.zmin - 10.0 - k as f64]
    }

    /// True when a robot at (x, y) has walked far enough from its slab centre `w` that its slabs
    /// must be placed again.
    pub fn needs_new_slabs(&self, w: Window, x: f64, y: f64) -> bool {
        let Some([cx, cy]) = self.window_centre(w) else { return false };
        self.slabs.is_some() && ((x - cx).abs() > SLAB_RECENTRE || (y - cy).abs() > SLAB_RECENTRE)
    }

    /// Places the slabs within `SLAB_REACH` of the grid sample `w` on a robot's box geoms, and
    /// parks the rest. A box's size, bounding sphere and bounding boxes are written with its
    /// pose: MuJoCo's broad and mid phase read them from the model. A parked box also stops
    /// colliding (contype and conaffinity 0 on the geom and its body), which takes its body out
    /// of MuJoCo's broad phase: on the grid a robot carries 42 boxes and uses at most 26 (8 on
    /// stairs down, none off the stairs), and the broad phase's sweep took 3.9 % of a profile's
    /// samples with the parked ones in it and 1.0 % without them. A
    /// parked box is far below the ground and touches nothing, so no contact changes.
    pub fn write_slabs(&self, data: &mut mj::Data, slots: &SlabSlots, w: Window) {
        let (Some(solid), Some(centre)) = (&self.slabs, self.window_centre(w)) else { return };
        let near: Vec<_> = solid.near(centre[0], centre[1], SLAB_REACH).collect();
        assert!(near.len() <= slots.body.len(), "{} slabs within reach of ({:.2}, {:.2}), {} boxes: Ground::new counts too few", near.len(), centre[0], centre[1], slots.body.len());
        for k in 0..slots.body.len() {
            let (pos, half, placed) = match near.get(k) {
                Some(b) => (b.centre, b.half, true),
                None => (self.parked(k, centre), [0.01; 3], false),
            };
            let g = slots.geom[k];
            let aabb = [0.0, 0.0, 0.0, half[0], half[1], half[2]];
            let model: &mut MjModel = unsafe { data.model_mut() };
            slots.set_colliding(model, k, placed);
            model.geom_size_mut()[g] = half;
            model.geom_aabb_mut()[g] = aabb;
            model.geom_rbound_mut()[g] = (half[0] * half[0] + half[1] * half[1] + half[2] * half[2]).sqrt();
            for &node in &slots.bvh[k] {
                model.bvh_aabb_mut()[node] = aabb;
            }
            place_mocap(data, slots.body[k], slots.mocap[k], g, pos);
        }
    }
}

/// Moves a mocap body (and its geom at the body's origin) to `p`. The position is written to the
/// model as well as to `mocap_pos`, because `mj_resetData` sets `mocap_pos` from the model, and to
/// the body's and geom's world positions in `data`, so rays see the move before the next
/// kinematics pass.
fn place_mocap(data: &mut mj::Data, body: usize, mocap: usize, geom: usize, p: [f64; 3]) {
    let model: &mut MjModel = unsafe { data.model_mut() };
    mj::body_pos_mut(model)[3 * body..3 * body + 3].copy_from_slice(&p);
    mj::mocap_pos_mut(data)[3 * mocap..3 * mocap + 3].copy_from_slice(&p);
    mj::xpos_mut(data)[3 * body..3 * body + 3].copy_from_slice(&p);
    mj::geom_xpos_mut(data)[3 * geom..3 * geom + 3].copy_from_slice(&p);
}

/// Sets the top of a window's heightfield (its size z) with the geom size, bounding box and
/// bounding sphere MuJoCo's compiler derives from it (the heightfield's xy size and base stay).
fn set_hfield_top(model: &mut MjModel, window: &WindowBody, top: f64) {
    let g = window.geom;
    let hid = model.geom_dataid()[g] as usize;
    // SAFETY: a plain write of one size entry of a heightfield the model has.
    let size = unsafe { &mut model.hfield_size_mut()[hid] };
    size[2] = top;
    let [sx, sy, _, base] = *size;
    let aabb = [0.0, 0.0, (top - base) / 2.0, sx, sy, (top + base) / 2.0];
    model.geom_size_mut()[g][2] = (top + 2.0 * base) / 4.0;
    model.geom_aabb_mut()[g] = aabb;
    model.geom_rbound_mut()[g] = (sx * sx + sy * sy + top.max(base).powi(2)).sqrt();
    let adr = model.body_bvhadr()[window.body] as usize;
    model.bvh_aabb_mut()[adr] = aabb;
}

/// MJCF of slab box `k`: a mocap body holding the box and a point that collides with nothing.
/// The point makes the body a two-geom body, so that MuJoCo tests the box's oriented bounding box
/// against each robot geom before the exact test; for a pair of one-geom bodies (most robot
/// links) it would call the exact capsule-box test for every pair whose bounding spheres meet,
/// and a 3 m slab's sphere meets the whole leg. The inertial frame is pinned to the body frame
/// so that the box's bounding volumes are its half sizes around the body's origin.
pub fn slab_body_mjcf(k: usize, pos: [f64; 3], half: [f64; 3], friction: f64) -> String {
    format!(
        r#"<body name="{SLAB_BODY}{k}" mocap="true" pos="{} {} {}"><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/><geom name="{SLAB_BODY}{k}" type="box" size="{} {} {}" group="{GROUND_GROUP}" friction="{friction} 0.005 0.0001" contype="1" conaffinity="2" priority="0" rgba="0.62 0.6 0.55 1"/><geom type="sphere" size="0.001" contype="0" conaffinity="0" group="5" mass="0"/></body>"#,
        pos[0], pos[1], pos[2], half[0], half[1], half[2]
    )
}

/// The box geoms of a robot's model that carry stair slabs, per box: body, mocap index, geom,
/// and the body's bounding-volume nodes that hold the box (the root and the box's leaf).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SlabSlots {
    pub body: Vec<usize>,
    pub mocap: Vec<usize>,
    pub geom: Vec<usize>,
    pub bvh: Vec<Vec<usize>>,
}

impl SlabSlots {
    /// Lets box `k` collide with the robot (contype 1, conaffinity 2, as compiled) or with
    /// nothing (0 and 0), on its geom and its body, whose values MuJoCo's broad phase reads.
    pub(crate) fn set_colliding(&self, model: &mut MjModel, k: usize, on: bool) {
        let (ct, ca) = if on { (1, 2) } else { (0, 0) };
        model.geom_contype_mut()[self.geom[k]] = ct;
        model.geom_conaffinity_mut()[self.geom[k]] = ca;
        model.body_contype_mut()[self.body[k]] = ct;
        model.body_conaffinity_mut()[self.body[k]] = ca;
    }

    /// The slab boxes of a compiled model, or None when it has none.
    pub fn find(m: &MjModel) -> Option<Self> {
        let mv = mj::ModelView(m);
        let mut s = Self { body: Vec::new(), mocap: Vec::new(), geom: Vec::new(), bvh: Vec::new() };
        while let Ok(body) = mj::name2id(m, mj::OBJ_BODY, &format!("{SLAB_BODY}{}", s.body.len())) {
            let geom = mj::name2id(m, mj::OBJ_GEOM, &format!("{SLAB_BODY}{}", s.body.len())).expect("each slab body has its box geom");
            s.mocap.push(mv.body_mocapid()[body] as usize);
            let (adr, num) = (m.body_bvhadr()[body] as usize, m.body_bvhnum()[body] as usize);
            s.bvh.push((adr..adr + num).filter(|&n| m.bvh_nodeid()[n] < 0 || m.bvh_nodeid()[n] as usize == geom).collect());
            s.body.push(body);
            s.geom.push(geom);
        }
        (!s.body.is_empty()).then_some(s)
    }
}

/// Where a robot's heightfield window lives in its model: the mocap body, its mocap index and
/// the heightfield geom.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WindowBody {
    pub body: usize,
    pub mocap: usize,
    pub geom: usize,
}

impl WindowBody {
    /// The window of a compiled model, or None for a model on the plane.
    pub fn find(m: &MjModel) -> Option<Self> {
        let body = mj::name2id(m, mj::OBJ_BODY, TERRAIN_BODY).ok()?;
        let geom = mj::name2id(m, mj::OBJ_GEOM, "terrain").ok()?;
        let mocap = mj::ModelView(m).body_mocapid()[body];
        assert!(mocap >= 0, "the terrain window body must be a mocap body");
        Some(Self { body, mocap: mocap as usize, geom })
    }
}
