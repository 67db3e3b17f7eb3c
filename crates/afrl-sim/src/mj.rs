//! Thin, plain-array access to one MuJoCo simulation (model + data) through mujoco-rs.
//!
//! A robot owns its model copy so that friction, mass and its terrain window can differ per
//! robot (MuJoCo's own way of batching different models, as `mjb_setModels` does), or shares a
//! read-only model with the robots of its randomization bucket on the plane; nothing mutable is
//! shared, so robots step in parallel without locks.

use mujoco_rs::mujoco_c as ffi;
use mujoco_rs::prelude::{MjData, MjModel};
use std::ffi::CString;

pub type Data = MjData<RobotModel>;

/// A robot's MuJoCo model: its own copy, or one it shares with the robots whose randomized
/// parameters are the same (`domain_rand.buckets`). Sharing is only possible on the plane: a
/// terrain robot's model holds its own heightfield window. Bare stepping of data that share one
/// model is about 1.2x faster than of per-robot copies (docs/results/benchmarks.md).
pub enum RobotModel {
    Own(Box<MjModel>),
    Shared(std::sync::Arc<MjModel>),
}

impl RobotModel {
    pub fn is_shared(&self) -> bool {
        matches!(self, Self::Shared(_))
    }
}

impl From<MjModel> for RobotModel {
    fn from(m: MjModel) -> Self {
        Self::Own(Box::new(m))
    }
}

impl std::ops::Deref for RobotModel {
    type Target = MjModel;
    fn deref(&self) -> &MjModel {
        match self {
            Self::Own(m) => m,
            Self::Shared(m) => m,
        }
    }
}

impl std::ops::DerefMut for RobotModel {
    /// A shared model is written only while one robot holds it (e.g. at construction).
    fn deref_mut(&mut self) -> &mut MjModel {
        match self {
            Self::Own(m) => m,
            Self::Shared(m) => std::sync::Arc::get_mut(m).expect("a robot wrote the MuJoCo model it shares with other robots"),
        }
    }
}

// SAFETY: both variants own a heap model that stays in place while the value lives, and
// deref/deref_mut return that same model.
unsafe impl mujoco_rs::wrappers::mj_model::traits::ModelType for RobotModel {}
unsafe impl mujoco_rs::wrappers::mj_model::traits::ModelTypeMut for RobotModel {}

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

/// Plain-array views of a model through the binding's accessors (vectors flattened, so
/// `geom_friction()[3 * g]` is geom g's sliding friction).
pub struct ModelView<'a>(pub &'a MjModel);

impl<'a> ModelView<'a> {
    pub fn body_mass(&self) -> &'a [f64] {
        self.0.body_mass()
    }
    pub fn body_parentid(&self) -> &'a [i32] {
        self.0.body_parentid()
    }
    pub fn body_mocapid(&self) -> &'a [i32] {
        self.0.body_mocapid()
    }
    pub fn geom_bodyid(&self) -> &'a [i32] {
        self.0.geom_bodyid()
    }
    pub fn geom_friction(&self) -> &'a [f64] {
        self.0.geom_friction().as_flattened()
    }
    pub fn geom_size(&self) -> &'a [f64] {
        self.0.geom_size().as_flattened()
    }
    /// mjtGeom codes (2 = sphere, ...). The binding types them as an enum; the raw array is
    /// read because the tests compare codes.
    pub fn geom_type(&self) -> &'a [i32] {
        let m = self.0.ffi();
        // SAFETY: geom_type holds ngeom ints for the lifetime of the model.
        unsafe { std::slice::from_raw_parts(m.geom_type, m.ngeom as usize) }
    }
    pub fn geom_contype(&self) -> &'a [i32] {
        self.0.geom_contype()
    }
    pub fn jnt_qposadr(&self) -> &'a [i32] {
        self.0.jnt_qposadr()
    }
    pub fn jnt_dofadr(&self) -> &'a [i32] {
        self.0.jnt_dofadr()
    }
    pub fn jnt_range(&self) -> &'a [f64] {
        self.0.jnt_range().as_flattened()
    }
    pub fn actuator_ctrlrange(&self) -> &'a [f64] {
        self.0.actuator_ctrlrange().as_flattened()
    }
}

/// Mutable arrays of a model: only parameters MuJoCo allows to change between steps.
pub fn geom_friction_mut(m: &mut MjModel) -> &mut [f64] {
    m.geom_friction_mut().as_flattened_mut()
}

/// Friction of the explicit contact pairs, five numbers each (tangent 1 and 2, spin, roll 1 and 2).
pub fn pair_friction_mut(m: &mut MjModel) -> &mut [f64] {
    m.pair_friction_mut().as_flattened_mut()
}

pub fn body_pos_mut(m: &mut MjModel) -> &mut [f64] {
    m.body_pos_mut().as_flattened_mut()
}

pub fn body_mass_mut(m: &mut MjModel) -> &mut [f64] {
    m.body_mass_mut()
}

/// All heightfield samples of the model (every hfield, concatenated), MuJoCo's f32 layout.
pub fn hfield_data_mut(m: &mut MjModel) -> &mut [f32] {
    m.hfield_data_mut()
}

/// Positions of the mocap bodies (3 per mocap body).
pub fn mocap_pos_mut(d: &mut Data) -> &mut [f64] {
    d.mocap_pos_mut().as_flattened_mut()
}

/// World positions of all bodies in a data.
pub fn xpos_mut(d: &mut Data) -> &mut [f64] {
    d.xpos_mut().as_flattened_mut()
}

/// World positions of all geoms in a data (so rays see a moved window at once).
pub fn geom_xpos_mut(d: &mut Data) -> &mut [f64] {
    d.geom_xpos_mut().as_flattened_mut()
}

/// Distance along a ray from `pnt` in direction `vec` to the ground (geoms of group
/// `ground_group` only), or -1.
/// (Raw: the binding's `ray` wants the data mutably, and rays are cast from shared borrows.)
pub fn ray_to_ground(d: &Data, pnt: [f64; 3], vec: [f64; 3], ground_group: usize) -> f64 {
    let mut geomid = -1;
    let mut group = [0u8; 6];
    group[ground_group] = 1;
    // SAFETY: model and data match; mj_ray only reads them; the out pointers are valid.
    unsafe { ffi::mj_ray(d.model().ffi(), d.ffi(), &pnt, &vec, group.as_ptr(), true, -1, &mut geomid, std::ptr::null_mut()) }
}

/// Plain-array views of a data through the binding's accessors (vectors flattened).
pub struct DataView<'a>(pub &'a Data);

impl<'a> DataView<'a> {
    pub fn qpos(&self) -> &'a [f64] {
        self.0.qpos()
    }
    pub fn qvel(&self) -> &'a [f64] {
        self.0.qvel()
    }
    pub fn qacc(&self) -> &'a [f64] {
        self.0.qacc()
    }
    pub fn xpos(&self) -> &'a [f64] {
        self.0.xpos().as_flattened()
    }
    pub fn xquat(&self) -> &'a [f64] {
        self.0.xquat().as_flattened()
    }
    pub fn xmat(&self) -> &'a [f64] {
        self.0.xmat().as_flattened()
    }
    pub fn geom_xpos(&self) -> &'a [f64] {
        self.0.geom_xpos().as_flattened()
    }
    pub fn actuator_force(&self) -> &'a [f64] {
        self.0.actuator_force()
    }

    pub fn time(&self) -> f64 {
        self.0.time()
    }

    /// The binding has no slice of the contact array, so it is read raw.
    pub fn contacts(&self) -> &'a [ffi::mjContact] {
        let d = self.0.ffi();
        if d.ncon <= 0 || d.contact.is_null() {
            return &[];
        }
        // SAFETY: MuJoCo keeps ncon valid contacts at `contact` until the next step.
        unsafe { std::slice::from_raw_parts(d.contact, d.ncon as usize) }
    }

    /// Number of times MuJoCo raised any warning (instability, too many contacts, ...).
    pub fn warning_count(&self, kind: usize) -> i32 {
        self.0.ffi().warning[kind].number
    }
}

pub fn view(d: &Data) -> DataView<'_> {
    DataView(d)
}

/// Mutable arrays of a data through the binding's accessors.
pub struct DataMut<'a>(pub &'a mut Data);

impl DataMut<'_> {
    pub fn qpos(&mut self) -> &mut [f64] {
        self.0.qpos_mut()
    }
    pub fn qvel(&mut self) -> &mut [f64] {
        self.0.qvel_mut()
    }
    pub fn ctrl(&mut self) -> &mut [f64] {
        self.0.ctrl_mut()
    }
    pub fn qfrc_applied(&mut self) -> &mut [f64] {
        self.0.qfrc_applied_mut()
    }
    pub fn qacc_warmstart(&mut self) -> &mut [f64] {
        self.0.qacc_warmstart_mut()
    }
}

pub fn view_mut(d: &mut Data) -> DataMut<'_> {
    DataMut(d)
}

pub fn step(d: &mut Data) {
    d.step()
}

pub fn forward(d: &mut Data) {
    d.forward()
}

pub fn reset(d: &mut Data) {
    d.reset()
}

/// Contact force of contact `i` in world coordinates, acting on `geom2` of the contact.
pub fn contact_force_world(d: &Data, i: usize) -> [f64; 3] {
    let f = d.contact_force(i);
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
    let v = d.object_velocity(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, body, false);
    [v[3], v[4], v[5]]
}

pub fn total_mass(m: &MjModel) -> f64 {
    unsafe { ffi::mj_getTotalmass(m.ffi()) }
}

/// MuJoCo's own version number, e.g. 3017000 for 3.17.0.
pub fn version() -> i32 {
    unsafe { ffi::mj_version() }
}
