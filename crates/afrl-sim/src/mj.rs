//! Thin, plain-array access to one MuJoCo simulation (model + data) through mujoco-rs.
//!
//! Each robot owns its model copy so that friction and mass can differ per robot (MuJoCo's own
//! way of batching different models, as `mjb_setModels` does); the copies share nothing mutable,
//! so robots step in parallel without locks.

use mujoco_rs::mujoco_c as ffi;
use mujoco_rs::prelude::{MjData, MjModel};
use std::ffi::CString;

pub type Data = MjData<Box<MjModel>>;

/// MuJoCo object type codes (mjtObj).
pub const OBJ_BODY: i32 = 1;
pub const OBJ_JOINT: i32 = 3;
pub const OBJ_GEOM: i32 = 5;

#[derive(Debug, thiserror::Error)]
pub enum MjError {
    #[error("MuJoCo could not compile the model: {0}")]
    Compile(String),
    #[error("the model has no {kind} named '{name}'")]
    MissingName { kind: &'static str, name: String },
}

pub fn compile(xml: &str) -> Result<MjModel, MjError> {
    MjModel::from_xml_string(xml).map_err(|e| MjError::Compile(e.to_string()))
}

pub fn name2id(m: &MjModel, obj: i32, name: &str) -> Result<usize, MjError> {
    let c = CString::new(name).expect("name without NUL");
    let id = unsafe { ffi::mj_name2id(m.ffi(), obj, c.as_ptr()) };
    if id < 0 {
        let kind = match obj {
            OBJ_BODY => "body",
            OBJ_JOINT => "joint",
            OBJ_GEOM => "geom",
            _ => "object",
        };
        return Err(MjError::MissingName { kind, name: name.to_string() });
    }
    Ok(id as usize)
}

/// Raw-array views of a model. All lengths come from the model sizes.
pub struct ModelView<'a>(pub &'a ffi::mjModel);

macro_rules! model_arr {
    ($name:ident, $ty:ty, $len:expr) => {
        pub fn $name(&self) -> &'a [$ty] {
            let m = self.0;
            unsafe { std::slice::from_raw_parts(m.$name, ($len)(m) as usize) }
        }
    };
}

impl<'a> ModelView<'a> {
    model_arr!(body_mass, f64, |m: &ffi::mjModel| m.nbody);
    model_arr!(body_parentid, i32, |m: &ffi::mjModel| m.nbody);
    model_arr!(body_mocapid, i32, |m: &ffi::mjModel| m.nbody);
    model_arr!(geom_bodyid, i32, |m: &ffi::mjModel| m.ngeom);
    model_arr!(geom_friction, f64, |m: &ffi::mjModel| m.ngeom * 3);
    model_arr!(geom_size, f64, |m: &ffi::mjModel| m.ngeom * 3);
    model_arr!(geom_type, i32, |m: &ffi::mjModel| m.ngeom);
    model_arr!(geom_contype, i32, |m: &ffi::mjModel| m.ngeom);
    model_arr!(jnt_qposadr, i32, |m: &ffi::mjModel| m.njnt);
    model_arr!(jnt_dofadr, i32, |m: &ffi::mjModel| m.njnt);
    model_arr!(jnt_range, f64, |m: &ffi::mjModel| m.njnt * 2);
    model_arr!(actuator_ctrlrange, f64, |m: &ffi::mjModel| m.nu * 2);
}

/// Mutable raw arrays of a model: only parameters MuJoCo allows to change between steps.
pub fn geom_friction_mut(m: &mut MjModel) -> &mut [f64] {
    let m = unsafe { m.ffi_mut() };
    unsafe { std::slice::from_raw_parts_mut(m.geom_friction, (m.ngeom * 3) as usize) }
}

pub fn body_pos_mut(m: &mut MjModel) -> &mut [f64] {
    let m = unsafe { m.ffi_mut() };
    unsafe { std::slice::from_raw_parts_mut(m.body_pos, (m.nbody * 3) as usize) }
}

/// Positions of the mocap bodies (3 per mocap body).
pub fn mocap_pos_mut(d: &mut Data) -> &mut [f64] {
    let n = d.model().ffi().nmocap as usize;
    let dd = unsafe { d.ffi_mut() };
    unsafe { std::slice::from_raw_parts_mut(dd.mocap_pos, 3 * n) }
}

/// World positions of all bodies in a data.
pub fn xpos_mut(d: &mut Data) -> &mut [f64] {
    let n = d.model().ffi().nbody as usize;
    let dd = unsafe { d.ffi_mut() };
    unsafe { std::slice::from_raw_parts_mut(dd.xpos, 3 * n) }
}

/// World positions of all geoms in a data (so rays see a moved window at once).
pub fn geom_xpos_mut(d: &mut Data) -> &mut [f64] {
    let n = d.model().ffi().ngeom as usize;
    let dd = unsafe { d.ffi_mut() };
    unsafe { std::slice::from_raw_parts_mut(dd.geom_xpos, 3 * n) }
}

/// All heightfield samples of the model (every hfield, concatenated), MuJoCo's f32 layout.
pub fn hfield_data_mut(m: &mut MjModel) -> &mut [f32] {
    let m = unsafe { m.ffi_mut() };
    unsafe { std::slice::from_raw_parts_mut(m.hfield_data, m.nhfielddata as usize) }
}

/// Distance along a ray from `pnt` in direction `vec` to the ground (geoms of group
/// `ground_group` only), or -1.
pub fn ray_to_ground(d: &Data, pnt: [f64; 3], vec: [f64; 3], ground_group: usize) -> f64 {
    let mut geomid = -1;
    let mut group = [0u8; 6];
    group[ground_group] = 1;
    unsafe { ffi::mj_ray(d.model().ffi(), d.ffi(), &pnt, &vec, group.as_ptr(), true, -1, &mut geomid, std::ptr::null_mut()) }
}

pub fn body_mass_mut(m: &mut MjModel) -> &mut [f64] {
    let m = unsafe { m.ffi_mut() };
    unsafe { std::slice::from_raw_parts_mut(m.body_mass, m.nbody as usize) }
}

/// Raw-array views of a data.
pub struct DataView<'a>(pub &'a ffi::mjData, pub &'a ffi::mjModel);

macro_rules! data_arr {
    ($name:ident, $len:expr) => {
        pub fn $name(&self) -> &'a [f64] {
            let (d, m) = (self.0, self.1);
            unsafe { std::slice::from_raw_parts(d.$name, ($len)(m) as usize) }
        }
    };
}

impl<'a> DataView<'a> {
    data_arr!(qpos, |m: &ffi::mjModel| m.nq);
    data_arr!(qvel, |m: &ffi::mjModel| m.nv);
    data_arr!(qacc, |m: &ffi::mjModel| m.nv);
    data_arr!(xpos, |m: &ffi::mjModel| m.nbody * 3);
    data_arr!(xquat, |m: &ffi::mjModel| m.nbody * 4);
    data_arr!(xmat, |m: &ffi::mjModel| m.nbody * 9);
    data_arr!(geom_xpos, |m: &ffi::mjModel| m.ngeom * 3);
    data_arr!(actuator_force, |m: &ffi::mjModel| m.nu);

    pub fn time(&self) -> f64 {
        self.0.time
    }

    pub fn contacts(&self) -> &'a [ffi::mjContact] {
        let d = self.0;
        if d.ncon <= 0 || d.contact.is_null() {
            return &[];
        }
        unsafe { std::slice::from_raw_parts(d.contact, d.ncon as usize) }
    }

    /// Number of times MuJoCo raised any warning (instability, too many contacts, ...).
    pub fn warning_count(&self, kind: usize) -> i32 {
        self.0.warning[kind].number
    }
}

pub fn view(d: &Data) -> DataView<'_> {
    DataView(d.ffi(), d.model().ffi())
}

pub struct DataMut<'a>(pub &'a mut ffi::mjData, pub &'a ffi::mjModel);

macro_rules! data_arr_mut {
    ($name:ident, $len:expr) => {
        pub fn $name(&mut self) -> &mut [f64] {
            let m = self.1;
            unsafe { std::slice::from_raw_parts_mut(self.0.$name, ($len)(m) as usize) }
        }
    };
}

impl<'a> DataMut<'a> {
    data_arr_mut!(qpos, |m: &ffi::mjModel| m.nq);
    data_arr_mut!(qvel, |m: &ffi::mjModel| m.nv);
    data_arr_mut!(ctrl, |m: &ffi::mjModel| m.nu);
    data_arr_mut!(qfrc_applied, |m: &ffi::mjModel| m.nv);
    data_arr_mut!(qacc_warmstart, |m: &ffi::mjModel| m.nv);
}

/// Mutable arrays of a data. The model pointer is read-only and outlives the borrow.
pub fn view_mut(d: &mut Data) -> DataMut<'_> {
    let m: *const ffi::mjModel = d.model().ffi();
    let dd = unsafe { d.ffi_mut() };
    DataMut(dd, unsafe { &*m })
}

pub fn step(d: &mut Data) {
    let m: *const ffi::mjModel = d.model().ffi();
    unsafe { ffi::mj_step(m, d.ffi_mut()) }
}

pub fn forward(d: &mut Data) {
    let m: *const ffi::mjModel = d.model().ffi();
    unsafe { ffi::mj_forward(m, d.ffi_mut()) }
}

pub fn reset(d: &mut Data) {
    let m: *const ffi::mjModel = d.model().ffi();
    unsafe { ffi::mj_resetData(m, d.ffi_mut()) }
}

/// Contact force of contact `i` in world coordinates, acting on `geom2` of the contact.
pub fn contact_force_world(d: &Data, i: usize) -> [f64; 3] {
    let mut f = [0.0f64; 6];
    unsafe { ffi::mj_contactForce(d.model().ffi(), d.ffi(), i as i32, &mut f) };
    let c = &view(d).contacts()[i];
    // The contact frame's rows are its axes in world coordinates (normal first).
    let mut w = [0.0; 3];
    for (k, wk) in w.iter_mut().enumerate() {
        *wk = f[0] * c.frame[k] + f[1] * c.frame[3 + k] + f[2] * c.frame[6 + k];
    }
    w
}

/// Linear velocity (world frame) of a body's frame origin.
pub fn body_linear_velocity(d: &Data, body: usize) -> [f64; 3] {
    let mut v = [0.0f64; 6];
    unsafe { ffi::mj_objectVelocity(d.model().ffi(), d.ffi(), OBJ_BODY, body as i32, &mut v, 0) };
    [v[3], v[4], v[5]]
}

pub fn total_mass(m: &MjModel) -> f64 {
    unsafe { ffi::mj_getTotalmass(m.ffi()) }
}

/// MuJoCo's own version number, e.g. 3017000 for 3.17.0.
pub fn version() -> i32 {
    unsafe { ffi::mj_version() }
}
