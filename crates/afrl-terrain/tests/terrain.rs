use afrl_terrain::*;

fn single(spec: &str) -> Terrain {
    Terrain::from_spec(&spec.parse().unwrap(), &TerrainConfig::default()).unwrap().unwrap()
}

#[test]
fn stairs_measure_as_requested_and_are_climbable() {
    for h in [0.05, 0.07, 0.10, 0.15, 0.20] {
        for kind in ["stairs", "stairs-down", "straight-stairs"] {
            let t = single(&format!("{kind}:{h}"));
            let tile = &t.tiles[0];
            assert!((tile.measured - h).abs() < 1e-6, "{kind}:{h} measured {}", tile.measured);
            let tread = tile.tread_m.unwrap();
            // The G1 sole spans 0.17 m (contact spheres from -0.05 to 0.12 m).
            assert!(tread > 0.25 && tread < 0.4, "{kind}: tread {tread}");
        }
    }
}

#[test]
fn stairs_up_means_climbing_outward_from_the_spawn() {
    let t = single("stairs:0.15");
    let s = t.tiles[0].spawn;
    let here = t.height_at(s[0], s[1]).unwrap();
    let out = t.height_at(s[0] + 3.0, s[1]).unwrap();
    assert!(out > here + 0.5, "outward is higher: {here} -> {out}");
    let t = single("stairs-down:0.15");
    let s = t.tiles[0].spawn;
    assert!(t.height_at(s[0] + 3.0, s[1]).unwrap() < t.height_at(s[0], s[1]).unwrap() - 0.5);
}

#[test]
fn height_readings_step_by_the_step_height() {
    let t = single("straight-stairs:0.12");
    let mut levels: Vec<f64> = (0..200).map(|k| t.height_at(3.0 + k as f64 * 0.02, 4.0).unwrap()).collect();
    levels.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
    for w in levels.windows(2) {
        assert!(((w[1] - w[0]) - 0.12).abs() < 1e-5, "{w:?}");
    }
    assert!(levels.len() > 5);
}

#[test]
fn rough_slopes_and_random_fields_have_the_requested_variation() {
    for v in [0.1, 0.3, 0.5] {
        let t = single(&format!("slope:{v}"));
        assert!((t.tiles[0].measured - v).abs() < 1e-6, "slope:{v} measured {}", t.tiles[0].measured);
        let t = single(&format!("random:{v}"));
        assert!((t.tiles[0].measured - v).abs() < 1e-6);
    }
    let t = single("incline:0.2");
    assert!((t.tiles[0].measured - 0.2).abs() < 1e-5, "{}", t.tiles[0].measured);
    let t = single("obstacles:0.1");
    assert!((t.tiles[0].measured - 0.1).abs() < 1e-6);
}

#[test]
fn flat_is_flat_and_plane_needs_no_heights() {
    let t = single("flat");
    assert!(t.heights.iter().all(|&h| h == 0.0));
    assert!(Terrain::from_spec(&TerrainSpec::Plane, &TerrainConfig::default()).unwrap().is_none());
}

#[test]
fn grid_rows_get_harder_and_columns_follow_the_config() {
    let cfg = TerrainConfig::default();
    let t = Terrain::from_spec(&TerrainSpec::Grid, &cfg).unwrap().unwrap();
    assert_eq!(t.tiles.len(), cfg.num_rows * cfg.columns.len());
    for c in 0..cfg.columns.len() {
        let first = t.tile(0, c);
        let last = t.tile(cfg.num_rows - 1, c);
        assert!((first.requested - cfg.columns[c].range[0]).abs() < 1e-9);
        assert!((last.requested - cfg.columns[c].range[1]).abs() < 1e-9);
        for r in 0..cfg.num_rows {
            let tile = t.tile(r, c);
            assert!((tile.measured - tile.requested).abs() < 1e-5, "{:?} measured {}", tile.kind, tile.measured);
        }
    }
    // Tiles sit where their bounds say: the spawn of each is inside its own bounds.
    for tile in &t.tiles {
        let b = tile.bounds;
        assert!(tile.spawn[0] > b[0] && tile.spawn[0] < b[2] && tile.spawn[1] > b[1] && tile.spawn[1] < b[3]);
        assert!((t.height_at(tile.spawn[0], tile.spawn[1]).unwrap() - tile.spawn[2]).abs() < 0.51);
    }
    assert!(t.height_at(t.bounds()[2] + 1.0, 0.0).is_none(), "outside the terrain");
}

#[test]
fn same_seed_same_terrain() {
    let a = single("slope:0.3");
    let b = single("slope:0.3");
    assert_eq!(a.heights, b.heights);
    let mut cfg = TerrainConfig::default();
    cfg.seed = 7;
    let c = Terrain::from_spec(&"slope:0.3".parse().unwrap(), &cfg).unwrap().unwrap();
    assert_ne!(a.heights, c.heights);
}

#[test]
fn bad_configs_name_the_key() {
    let mut cfg = TerrainConfig::default();
    cfg.horizontal_scale = -1.0;
    assert!(cfg.validate().unwrap_err().to_string().contains("`horizontal_scale`"));
    let mut cfg = TerrainConfig::default();
    cfg.columns[0].kind = "lava".into();
    assert!(cfg.validate().unwrap_err().to_string().contains("`columns[0]`"));
}
