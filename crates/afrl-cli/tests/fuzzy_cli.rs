//! `afrl fuzzy ...` and `afrl bench fuzzy` as a user runs them.

use std::path::PathBuf;
use std::process::{Command, Output};

fn afrl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_afrl")).args(args).output().expect("run afrl")
}

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../afrl-fuzzy/tests/fixtures")
}

fn json(out: &Output) -> serde_json::Value {
    assert!(out.status.success(), "failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stdout)))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("afrl-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn eval_one_input_by_hand() {
    let fll = fixtures().join("hand.fll");
    let v = json(&afrl(&["fuzzy", "eval", "--fll", fll.to_str().unwrap(), "--input", "x=0.25", "--json"]));
    let o = &v["outputs"];
    assert!((o["y"].as_f64().unwrap() - 3.0).abs() < 1e-12);
    assert!((o["z"].as_f64().unwrap() - 2.0).abs() < 1e-12);
    assert!((o["t"].as_f64().unwrap() - 7.5).abs() < 1e-12);
    let text = afrl(&["fuzzy", "eval", "--fll", fll.to_str().unwrap(), "--input", "x = 0.5"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("y = 5"));
}

#[test]
fn eval_fld_reports_conformance() {
    let f = fixtures();
    let v = json(&afrl(&[
        "fuzzy", "eval", "--fll", f.join("hand.fll").to_str().unwrap(), "--fld", f.join("hand.fld").to_str().unwrap(), "--json",
    ]));
    assert_eq!(v["rows"], 5);
    assert_eq!(v["mismatched_rows"], 0);
    assert!(v["max_abs_error"].as_f64().unwrap() < 1e-9);
}

#[test]
fn eval_every_shared_engine_without_mismatch() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/conformance/fuzzylite");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        println!("note: {} not found; shared conformance skipped", dir.display());
        return;
    };
    let mut n = 0;
    for p in entries.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "fll")) {
        let v = json(&afrl(&["fuzzy", "eval", "--fll", p.to_str().unwrap(), "--fld", p.with_extension("fld").to_str().unwrap(), "--json"]));
        assert_eq!(v["mismatched_rows"], 0, "{}: {v}", p.display());
        assert!(v["rows"].as_u64().unwrap() > 0);
        n += 1;
    }
    assert_eq!(n, 20);
}

fn fails_with(args: &[&str], needle: &str) {
    let out = afrl(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded");
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: expected <{needle}> in\n{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_input_gives_clear_errors() {
    let dir = scratch("errors");
    let bad_key = dir.join("bad_key.fll");
    std::fs::write(&bad_key, "Engine: e\nInputVariable: a\n  rnage: 0 1\n").unwrap();
    let bad_num = dir.join("bad_num.fll");
    std::fs::write(&bad_num, "InputVariable: a\n  range: 0 1\n  term: t Triangle 0 0.5 x1\n").unwrap();
    let hand = fixtures().join("hand.fll");
    let wrong_cols = dir.join("wrong.fld");
    std::fs::write(&wrong_cols, "x y z t\n0.5 5 2.5\n").unwrap();
    let unknown_col = dir.join("unknown.fld");
    std::fs::write(&unknown_col, "x speed\n0.5 1\n").unwrap();
    let h = hand.to_str().unwrap();
    fails_with(&["fuzzy", "eval", "--fll", "/nonexistent/e.fll", "--input", "x=1"], "cannot read FLL file /nonexistent/e.fll");
    fails_with(&["fuzzy", "eval", "--fll", bad_key.to_str().unwrap(), "--input", "a=1"], "line 3: unknown key <rnage> in InputVariable");
    fails_with(&["fuzzy", "eval", "--fll", bad_num.to_str().unwrap(), "--input", "a=1"], "line 3: bad number <x1>");
    fails_with(&["fuzzy", "eval", "--fll", h, "--fld", wrong_cols.to_str().unwrap()], "line 2: expected 4 values, found 3");
    fails_with(&["fuzzy", "eval", "--fll", h, "--fld", unknown_col.to_str().unwrap()], "FLD column <speed> is not a variable");
    fails_with(&["fuzzy", "eval", "--fll", h, "--fld", "/nonexistent/d.fld"], "cannot read FLD file");
    fails_with(&["fuzzy", "eval", "--fll", h, "--input", "w=1"], "<w> is not an input variable");
    fails_with(&["fuzzy", "eval", "--fll", h, "--input", "x=abc"], "bad number <abc>");
    fails_with(&["fuzzy", "eval", "--fll", h, "--input", ""], "no value given for input variable <x>");
    fails_with(&["fuzzy", "eval", "--fll", h], "give --input");
    let _ = std::fs::remove_dir_all(&dir);
}

fn assert_png(p: &std::path::Path) {
    let bytes = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", p.display());
    assert!(bytes.len() > 2000, "{} is suspiciously small", p.display());
}

#[test]
fn plot_writes_membership_functions_and_surface() {
    let dir = scratch("plot");
    let fll = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../afrl-fuzzy/controllers/stability_supervisor.fll");
    let out = afrl(&["fuzzy", "plot", "--fll", fll.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--grid", "21"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["input_velocity_error.png", "input_stability_index.png", "output_penalty_multiplier.png", "surface_penalty_multiplier.png"] {
        assert_png(&dir.join(f));
    }
    let ts = scratch("plot-ts");
    let out = afrl(&["fuzzy", "plot", "--fll", fixtures().join("hand.fll").to_str().unwrap(), "--out", ts.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["input_x.png", "output_y.png", "output_t.png"] {
        assert_png(&ts.join(f));
    }
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&ts);
}

#[test]
fn bench_reports_both_rates() {
    let v = json(&afrl(&["bench", "fuzzy", "--json", "--seconds", "0.05", "--rows", "64"]));
    assert!(v["single_evals_per_s"].as_f64().unwrap() > 0.0);
    assert!(v["batch_evals_per_s"].as_f64().unwrap() > 0.0);
    assert_eq!(v["batch_rows"], 64);
}
