//! Fetches MuJoCo 3.17.0 from the official `mujoco==3.17.0` wheel on PyPI into
//! `third_party/mujoco/{lib,include}` (git-ignored) when it is not there yet.
//!
//! mujoco-rs locates the library through `third_party/mujoco/pkgconfig/mujoco.pc`
//! (see `.cargo/config.toml`). pkg-config only reads that file, so the library itself just has
//! to exist by the time the final binaries are linked, which happens after every build script of
//! their dependencies (this one included) has finished.

use std::path::{Path, PathBuf};
use std::process::Command;

const VERSION: &str = "3.17.0";

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap())
        .join("../..")
        .canonicalize()
        .expect("workspace root");
    let mj = root.join("third_party/mujoco");
    let lib_dir = mj.join("lib");
    let lib = lib_dir.join(format!("libmujoco.so.{VERSION}"));
    println!("cargo::rerun-if-changed={}", lib.display());
    if std::env::var("MUJOCO_DYNAMIC_LINK_DIR").is_ok() || std::env::var("MUJOCO_STATIC_LINK_DIR").is_ok() {
        return; // the user brings their own MuJoCo
    }
    if !lib.is_file() {
        if let Err(msg) = fetch(&mj) {
            panic!("\n\nafrl could not set up MuJoCo {VERSION}:\n{msg}\n");
        }
    }
    let link = lib_dir.join("libmujoco.so");
    if !link.exists() {
        std::os::unix::fs::symlink(format!("libmujoco.so.{VERSION}"), &link).expect("symlink libmujoco.so");
    }
}

fn fetch(mj: &Path) -> Result<(), String> {
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let pip_ok = Command::new(&python)
        .args(["-m", "pip", "--version"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !pip_ok {
        return Err(format!(
            "  `{python} -m pip` is not available. MuJoCo is taken from the official PyPI wheel \
             `mujoco=={VERSION}`, which needs Python 3 with pip.\n  \
             Fix: install them (Debian/Ubuntu: `sudo apt-get install python3 python3-pip`) and \
             build again, or put libmujoco.so.{VERSION} into {} yourself.",
            mj.join("lib").display()
        ));
    }
    let wheel_dir = mj.join("wheel");
    std::fs::create_dir_all(&wheel_dir).map_err(|e| e.to_string())?;
    let status = Command::new(&python)
        .args(["-m", "pip", "download", "--no-deps", "--only-binary=:all:", "--disable-pip-version-check", "-q"])
        .arg(format!("mujoco=={VERSION}"))
        .arg("-d")
        .arg(&wheel_dir)
        .status()
        .map_err(|e| e.to_string())?;
    if !status.success() {
        return Err(format!(
            "  `pip download mujoco=={VERSION}` failed (no network, or no wheel for this platform).\n  \
             Fix: make PyPI reachable, or put libmujoco.so.{VERSION} into {}.",
            mj.join("lib").display()
        ));
    }
    // Unpack only the shared library and the headers; zipfile is in every Python.
    let script = r#"
import glob, os, shutil, sys, zipfile
wheel_dir, dest, version = sys.argv[1], sys.argv[2], sys.argv[3]
wheels = sorted(glob.glob(os.path.join(wheel_dir, f"mujoco-{version}-*.whl")))
if not wheels:
    sys.exit("no mujoco wheel was downloaded")
with zipfile.ZipFile(wheels[-1]) as z:
    for name in z.namelist():
        if name == f"mujoco/libmujoco.so.{version}":
            out = os.path.join(dest, "lib", os.path.basename(name))
        elif name.startswith("mujoco/include/") and not name.endswith("/"):
            out = os.path.join(dest, "include", name[len("mujoco/include/"):])
        else:
            continue
        os.makedirs(os.path.dirname(out), exist_ok=True)
        tmp = out + ".part"
        with z.open(name) as src, open(tmp, "wb") as dst:
            shutil.copyfileobj(src, dst)
        os.replace(tmp, out)
"#;
    let status = Command::new(&python)
        .arg("-c")
        .arg(script)
        .arg(&wheel_dir)
        .arg(mj)
        .arg(VERSION)
        .status()
        .map_err(|e| e.to_string())?;
    if !status.success() || !mj.join(format!("lib/libmujoco.so.{VERSION}")).is_file() {
        return Err("  unpacking the mujoco wheel failed (see the Python error above).".into());
    }
    Ok(())
}
