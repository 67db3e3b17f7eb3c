//! Offscreen pictures of a simulation with MuJoCo's own renderer, on a machine without a GPU or
//! display: an OpenGL context from EGL on Mesa's surfaceless platform (software rasterizer).
//! libEGL is opened at run time, so nothing here is needed to build or to train; without it,
//! [`Renderer::new`] says which Debian packages provide it.

use crate::mj::Data;
use mujoco_rs::mujoco_c as ffi;
use mujoco_rs::prelude::MjModel;
use std::ffi::{c_void, CString};
use std::mem::MaybeUninit;

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("offscreen rendering needs EGL with Mesa ({0}); on Debian/Ubuntu: apt-get install libegl1 libgl1-mesa-dri")]
    Egl(String),
    #[error("image size {0}x{1} is out of range (1..=4096)")]
    Size(usize, usize),
}

type EglGetDisplay = unsafe extern "C" fn(*mut c_void) -> *mut c_void;
type EglGetPlatformDisplay = unsafe extern "C" fn(u32, *mut c_void, *const i32) -> *mut c_void;
type EglGetProcAddress = unsafe extern "C" fn(*const i8) -> *mut c_void;
type EglInitialize = unsafe extern "C" fn(*mut c_void, *mut i32, *mut i32) -> u32;
type EglChooseConfig = unsafe extern "C" fn(*mut c_void, *const i32, *mut *mut c_void, i32, *mut i32) -> u32;
type EglBindApi = unsafe extern "C" fn(u32) -> u32;
type EglCreateContext = unsafe extern "C" fn(*mut c_void, *mut c_void, *mut c_void, *const i32) -> *mut c_void;
type EglMakeCurrent = unsafe extern "C" fn(*mut c_void, *mut c_void, *mut c_void, *mut c_void) -> u32;
type EglDestroyContext = unsafe extern "C" fn(*mut c_void, *mut c_void) -> u32;
type EglTerminate = unsafe extern "C" fn(*mut c_void) -> u32;

const EGL_PLATFORM_SURFACELESS_MESA: u32 = 0x31DD;
const EGL_OPENGL_API: u32 = 0x30A2;
#[rustfmt::skip]
const CONFIG: [i32; 19] = [
    0x3024, 8, 0x3023, 8, 0x3022, 8, 0x3021, 8, // red, green, blue, alpha sizes
    0x3025, 24, 0x3026, 8,                      // depth, stencil
    0x3033, 0x0001,                             // surface type: pbuffer
    0x3040, 0x0008,                             // renderable type: OpenGL
    0x303F, 0x308E,                             // colour buffer: RGB
    0x3038,                                     // none
];

/// An EGL display and a current OpenGL context; released on drop.
struct GlContext {
    _lib: libloading::Library,
    display: *mut c_void,
    context: *mut c_void,
    destroy: EglDestroyContext,
    terminate: EglTerminate,
    make_current: EglMakeCurrent,
}

impl GlContext {
    fn new() -> Result<Self, RenderError> {
        let err = |s: &str| RenderError::Egl(s.to_string());
        // SAFETY: loading the system's EGL runs only its initializers; every symbol below is
        // looked up by its standard name and called with the EGL 1.4/1.5 signature.
        unsafe {
            let lib = libloading::Library::new("libEGL.so.1").map_err(|e| err(&format!("cannot open libEGL.so.1: {e}")))?;
            macro_rules! sym {
                ($t:ty, $n:literal) => {
                    *lib.get::<$t>($n).map_err(|e| err(&format!("{} missing: {e}", String::from_utf8_lossy(&$n[..$n.len() - 1]))))?
                };
            }
            let get_proc: EglGetProcAddress = sym!(EglGetProcAddress, b"eglGetProcAddress\0");
            let get_display: EglGetDisplay = sym!(EglGetDisplay, b"eglGetDisplay\0");
            let initialize: EglInitialize = sym!(EglInitialize, b"eglInitialize\0");
            let choose: EglChooseConfig = sym!(EglChooseConfig, b"eglChooseConfig\0");
            let bind: EglBindApi = sym!(EglBindApi, b"eglBindAPI\0");
            let create: EglCreateContext = sym!(EglCreateContext, b"eglCreateContext\0");
            let make_current: EglMakeCurrent = sym!(EglMakeCurrent, b"eglMakeCurrent\0");
            let destroy: EglDestroyContext = sym!(EglDestroyContext, b"eglDestroyContext\0");
            let terminate: EglTerminate = sym!(EglTerminate, b"eglTerminate\0");
            // Surfaceless first (no X server, no GPU); the default display otherwise.
            let name = CString::new("eglGetPlatformDisplayEXT").unwrap();
            let platform = get_proc(name.as_ptr());
            let mut display = std::ptr::null_mut();
            if !platform.is_null() {
                let f: EglGetPlatformDisplay = std::mem::transmute(platform);
                display = f(EGL_PLATFORM_SURFACELESS_MESA, std::ptr::null_mut(), std::ptr::null());
            }
            if display.is_null() {
                display = get_display(std::ptr::null_mut());
            }
            let (mut major, mut minor) = (0, 0);
            if display.is_null() || initialize(display, &mut major, &mut minor) == 0 {
                return Err(err("no EGL display could be initialized"));
            }
            let mut config = std::ptr::null_mut();
            let mut n = 0;
            if choose(display, CONFIG.as_ptr(), &mut config, 1, &mut n) == 0 || n < 1 {
                terminate(display);
                return Err(err("no RGBA8/depth24 OpenGL config"));
            }
            if bind(EGL_OPENGL_API) == 0 {
                terminate(display);
                return Err(err("desktop OpenGL is not available through EGL"));
            }
            let context = create(display, config, std::ptr::null_mut(), std::ptr::null());
            if context.is_null() || make_current(display, std::ptr::null_mut(), std::ptr::null_mut(), context) == 0 {
                terminate(display);
                return Err(err("cannot create or bind a surfaceless OpenGL context"));
            }
            Ok(Self { _lib: lib, display, context, destroy, terminate, make_current })
        }
    }
}

impl Drop for GlContext {
    fn drop(&mut self) {
        // SAFETY: the handles came from this library and are released once.
        unsafe {
            (self.make_current)(self.display, std::ptr::null_mut(), std::ptr::null_mut(), std::ptr::null_mut());
            (self.destroy)(self.display, self.context);
            (self.terminate)(self.display);
        }
    }
}

/// Where the camera looks from, relative to the point it tracks.
#[derive(Clone, Copy, Debug)]
pub struct View {
    pub distance: f64,
    /// Degrees, MuJoCo's free-camera convention (the camera looks along azimuth).
    pub azimuth: f64,
    pub elevation: f64,
}

impl Default for View {
    fn default() -> Self {
        Self { distance: 3.2, azimuth: 135.0, elevation: -20.0 }
    }
}

/// MuJoCo's scene and GPU context for one model, drawing into an offscreen buffer.
pub struct Renderer {
    width: usize,
    height: usize,
    scene: Box<ffi::mjvScene>,
    context: Box<ffi::mjrContext>,
    option: Box<ffi::mjvOption>,
    camera: Box<ffi::mjvCamera>,
    rgb: Vec<u8>,
    // Dropped last: MuJoCo's context must be freed while the GL context is current.
    gl: GlContext,
}

impl Renderer {
    /// A renderer for `model` (its offscreen buffer is resized to the image on a copy).
    pub fn new(model: &MjModel, width: usize, height: usize) -> Result<Self, RenderError> {
        if !(1..=4096).contains(&width) || !(1..=4096).contains(&height) {
            return Err(RenderError::Size(width, height));
        }
        let gl = GlContext::new()?;
        // SAFETY: the structs are plain C data initialized by MuJoCo's own default functions
        // before use; the model pointer stays valid for the calls that read it.
        unsafe {
            // A shallow copy of the model header that differs only in its offscreen size; it
            // owns nothing (the arrays stay the model's), so letting it go frees nothing.
            let mut m: ffi::mjModel = std::ptr::read(model.ffi());
            m.vis.global.offwidth = width as i32;
            m.vis.global.offheight = height as i32;
            let mut scene: Box<ffi::mjvScene> = Box::new(MaybeUninit::zeroed().assume_init());
            let mut context: Box<ffi::mjrContext> = Box::new(MaybeUninit::zeroed().assume_init());
            let mut option: Box<ffi::mjvOption> = Box::new(MaybeUninit::zeroed().assume_init());
            let mut camera: Box<ffi::mjvCamera> = Box::new(MaybeUninit::zeroed().assume_init());
            ffi::mjv_defaultScene(&mut *scene);
            ffi::mjv_makeScene(&m, &mut *scene, 4000);
            ffi::mjv_defaultOption(&mut *option);
            ffi::mjv_defaultCamera(&mut *camera);
            ffi::mjr_defaultContext(&mut *context);
            ffi::mjr_makeContext(&m, &mut *context, ffi::mjtFontScale::mjFONTSCALE_100 as i32);
            ffi::mjr_setBuffer(ffi::mjtFramebuffer::mjFB_OFFSCREEN as i32, &mut *context);
            if context.currentBuffer != ffi::mjtFramebuffer::mjFB_OFFSCREEN as i32 {
                return Err(RenderError::Egl("MuJoCo could not use the offscreen buffer".into()));
            }
            Ok(Self { width, height, scene, context, option, camera, rgb: vec![0; width * height * 3], gl })
        }
    }

    /// One RGB frame (rows top to bottom) of `data`, the camera tracking `lookat`.
    pub fn render(&mut self, data: &Data, lookat: [f64; 3], view: View) -> &[u8] {
        let (m, d) = (data.model().ffi(), data.ffi());
        let cam = &mut *self.camera;
        cam.type_ = ffi::mjtCamera::mjCAMERA_FREE as i32;
        cam.lookat = lookat;
        cam.distance = view.distance;
        cam.azimuth = view.azimuth;
        cam.elevation = view.elevation;
        let viewport = ffi::mjrRect { left: 0, bottom: 0, width: self.width as i32, height: self.height as i32 };
        // SAFETY: model and data belong together (one Data); the scene and context were made
        // for a model of the same sizes; the pixel buffer holds width * height * 3 bytes.
        unsafe {
            // Heightfield windows are rewritten as robots move: upload them every frame.
            for h in 0..m.nhfield {
                ffi::mjr_uploadHField(m, &*self.context, h as i32);
            }
            ffi::mjv_updateScene(m, d as *const _ as *mut _, &*self.option, std::ptr::null(), cam, ffi::mjtCatBit::mjCAT_ALL as i32, &mut *self.scene);
            ffi::mjr_render(viewport, &mut *self.scene, &*self.context);
            ffi::mjr_readPixels(self.rgb.as_mut_ptr(), std::ptr::null_mut(), viewport, &*self.context);
        }
        // OpenGL rows run bottom to top.
        let row = self.width * 3;
        for y in 0..self.height / 2 {
            let (a, b) = self.rgb.split_at_mut((self.height - 1 - y) * row);
            a[y * row..(y + 1) * row].swap_with_slice(&mut b[..row]);
        }
        &self.rgb
    }

    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        // SAFETY: made by mjv_makeScene / mjr_makeContext with the GL context still current.
        unsafe {
            ffi::mjr_freeContext(&mut *self.context);
            ffi::mjv_freeScene(&mut *self.scene);
        }
        let _ = &self.gl;
    }
}
