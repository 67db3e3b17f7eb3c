//! Reproduces fuzzylite's own outputs: the project's hand-computed FLD always, and every engine
//! of ../shared/conformance/fuzzylite when that folder exists.

use std::path::{Path, PathBuf};

use afrl_fuzzy::{engine_from_fll, fld};

fn check(fll: &Path, fld_path: &Path) -> fld::Report {
    let mut engine = engine_from_fll(&std::fs::read_to_string(fll).unwrap()).unwrap_or_else(|e| panic!("{}: {e}", fll.display()));
    let data = fld::parse(&std::fs::read_to_string(fld_path).unwrap()).unwrap();
    fld::check(&mut engine, &data).unwrap()
}

#[test]
fn project_fixture_matches_hand_computed_outputs() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let r = check(&dir.join("hand.fll"), &dir.join("hand.fld"));
    assert_eq!((r.rows, r.mismatched_rows), (5, 0), "{r:?}");
    assert!(r.max_abs_error < 1e-9, "{r:?}");
}

#[test]
fn every_shared_fuzzylite_engine_matches() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/conformance/fuzzylite");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        println!("note: {} not found; shared conformance skipped", dir.display());
        return;
    };
    let mut files: Vec<PathBuf> = entries.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "fll")).collect();
    files.sort();
    assert!(!files.is_empty());
    let mut failures = Vec::new();
    for fll in &files {
        let r = check(fll, &fll.with_extension("fld"));
        println!("{}: rows {} max_abs_error {:e} mismatched_rows {}", fll.display(), r.rows, r.max_abs_error, r.mismatched_rows);
        if r.mismatched_rows != 0 || r.rows == 0 {
            failures.push(format!("{}: {r:?}", fll.display()));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn fld_errors_are_reported() {
    let mut engine = engine_from_fll(include_str!("fixtures/hand.fll")).unwrap();
    let wrong_columns = fld::parse("x y\n0.5 1 2\n").unwrap_err();
    assert!(wrong_columns.contains("line 2: expected 2 values, found 3"), "{wrong_columns}");
    assert!(fld::parse("x y\n0.5 abc\n").unwrap_err().contains("line 2: bad number <abc>"));
    assert!(fld::parse("").is_err());
    let unknown = fld::parse("x w\n0.5 1\n").unwrap();
    assert!(fld::check(&mut engine, &unknown).unwrap_err().contains("<w> is not a variable"));
    let missing = fld::parse("y\n1\n").unwrap();
    assert!(fld::check(&mut engine, &missing).unwrap_err().contains("no column for input variable <x>"));
    // A wrong expectation is counted, NaN against a number too.
    let off = fld::parse("x y z t\n0.5 5.001 2.5 5\n0.5 5 nan 5\n0.5 5 2.5 5\n").unwrap();
    let r = fld::check(&mut engine, &off).unwrap();
    assert_eq!((r.rows, r.mismatched_rows), (3, 2));
    assert!((r.max_abs_error - 0.001).abs() < 1e-9);
    assert_eq!(r.first_mismatch.unwrap().row, 1);
}
