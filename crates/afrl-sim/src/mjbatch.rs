//! A small FFI block for MuJoCo 3.17's batch API (`mjbatch.h`, exported by libmujoco but not
//! wrapped by mujoco-rs), used only to measure it against rayon over per-robot data.

use mujoco_rs::mujoco_c::{mjData, mjModel};
use std::os::raw::{c_char, c_int, c_void};

#[repr(C)]
pub struct MjBatch {
    _private: [u8; 0],
}

#[repr(C)]
pub struct MjBatchConfig {
    pub nthread: c_int,
    pub persistent: u8,
}

pub type MjBatchFunc = unsafe extern "C" fn(m: *const mjModel, d: *mut mjData, sim: c_int, arg: *mut c_void);

unsafe extern "C" {
    pub fn mjb_defaultConfig(config: *mut MjBatchConfig);
    pub fn mjb_makeBatch(m: *const mjModel, nsim: c_int, config: *const MjBatchConfig, error: *mut c_char, error_sz: c_int) -> *mut MjBatch;
    pub fn mjb_deleteBatch(b: *mut MjBatch);
    pub fn mjb_apply(b: *mut MjBatch, ids: *const c_int, nid: c_int, func: MjBatchFunc, arg: *mut c_void, save: c_int) -> c_int;
    pub fn mjb_nthread(b: *const MjBatch) -> c_int;
}

/// Owns an mjBatch of `nsim` simulations of a copy of `m`, one persistent mjData each.
pub struct Batch(*mut MjBatch);

impl Batch {
    pub fn new(m: &mjModel, nsim: usize, nthread: usize) -> Result<Self, String> {
        let mut cfg = MjBatchConfig { nthread: 0, persistent: 0 };
        unsafe { mjb_defaultConfig(&mut cfg) };
        cfg.nthread = nthread as c_int;
        cfg.persistent = 1;
        let mut err = [0 as c_char; 512];
        let b = unsafe { mjb_makeBatch(m, nsim as c_int, &cfg, err.as_mut_ptr(), err.len() as c_int) };
        if b.is_null() {
            let msg = unsafe { std::ffi::CStr::from_ptr(err.as_ptr()) }.to_string_lossy().into_owned();
            return Err(format!("mjb_makeBatch failed: {msg}"));
        }
        Ok(Self(b))
    }

    pub fn threads(&self) -> usize {
        unsafe { mjb_nthread(self.0) as usize }
    }

    /// Runs `f` on every simulation on MuJoCo's thread pool.
    pub fn apply<F: Fn(*const mjModel, *mut mjData) + Sync>(&mut self, f: &F) -> usize {
        unsafe extern "C" fn tramp<F: Fn(*const mjModel, *mut mjData) + Sync>(m: *const mjModel, d: *mut mjData, _sim: c_int, arg: *mut c_void) {
            let f = unsafe { &*(arg as *const F) };
            f(m, d);
        }
        unsafe { mjb_apply(self.0, std::ptr::null(), 0, tramp::<F>, f as *const F as *mut c_void, 1) as usize }
    }
}

impl Drop for Batch {
    fn drop(&mut self) {
        unsafe { mjb_deleteBatch(self.0) }
    }
}
