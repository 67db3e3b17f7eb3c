//! `afrl render` as users run it: MuJoCo's renderer offscreen through EGL + Mesa.
use std::path::{Path, PathBuf};
use std::process::Command;

fn afrl(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_afrl")).args(args).output().expect("run afrl");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("afrl-render-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn walker() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/results/flat-walk/policy.safetensors").display().to_string()
}

/// Without EGL the command must fail naming the packages; with it, it must draw.
fn egl_missing(stderr: &str) -> bool {
    if stderr.contains("needs EGL with Mesa") && stderr.contains("libgl1-mesa-dri") {
        eprintln!("SKIPPED: no EGL on this machine ({})", stderr.trim());
        return true;
    }
    false
}

#[test]
fn png_frame_shows_the_robot_on_the_floor() {
    let out = tmp("walker.png");
    let (code, stdout, stderr) = afrl(&["render", "--policy", &walker(), "--out", out.to_str().unwrap(), "--seconds", "1", "--width", "160", "--height", "120"]);
    if code != 0 && egl_missing(&stderr) {
        return;
    }
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("1 frame(s) of 160x120"), "{stdout}");
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&out).unwrap()));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (160, 120));
    let px = &buf[..info.buffer_size()];
    // The floor is light grey, the robot dark grey, the sky black: the picture is not uniform,
    // and the centre column (where the tracked robot stands) holds robot-coloured pixels.
    let mean = px.iter().map(|&v| v as f64).sum::<f64>() / px.len() as f64;
    let var = px.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / px.len() as f64;
    assert!(var.sqrt() > 20.0, "a real picture, not a blank buffer (std {})", var.sqrt());
    let centre_dark = (40..100).filter(|y| {
        let i = (y * 160 + 80) * 3;
        px[i] > 40 && px[i] < 150 && (px[i] as i32 - px[i + 2] as i32).abs() < 30
    });
    assert!(centre_dark.count() > 5, "the robot stands in the middle of the frame");
}

#[test]
fn gif_has_one_frame_per_interval() {
    let out = tmp("walker.gif");
    let (code, stdout, stderr) = afrl(&["render", "--policy", &walker(), "--out", out.to_str().unwrap(), "--seconds", "1", "--fps", "10", "--width", "96", "--height", "72"]);
    if code != 0 && egl_missing(&stderr) {
        return;
    }
    assert_eq!(code, 0, "{stderr}");
    // 1 s at 50 Hz = 50 policy steps, a frame every 5 steps, first and last included: 11.
    assert!(stdout.contains("11 frame(s)"), "{stdout}");
    let mut dec = gif::DecodeOptions::new();
    dec.set_color_output(gif::ColorOutput::RGBA);
    let mut d = dec.read_info(std::fs::File::open(&out).unwrap()).unwrap();
    let mut n = 0;
    while let Some(f) = d.read_next_frame().unwrap() {
        assert_eq!((f.width, f.height), (96, 72));
        assert_eq!(f.delay, 10, "1/10 s per frame, in GIF's 1/100 s units");
        n += 1;
    }
    assert_eq!(n, 11);
}

#[test]
fn bad_output_names_are_refused() {
    let (code, _, stderr) = afrl(&["render", "--policy", &walker(), "--out", tmp("x.jpg").to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(stderr.contains(".gif or .png"), "{stderr}");
    let (code, _, stderr) = afrl(&["render", "--policy", &walker(), "--out", tmp("y.png").to_str().unwrap(), "--view", "0,1,2"]);
    assert_ne!(code, 0);
    assert!(stderr.contains("--view"), "{stderr}");
}
