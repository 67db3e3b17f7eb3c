//! The project's TOML config file: `[env]` (and, as they land, the learner's and the method's
//! tables). Unknown keys anywhere and out-of-range values are errors that name the key.
use anyhow::{Context, Result};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConfigFile {
    pub train: TrainConfig,
    pub env: afrl_sim::EnvConfig,
    pub ppo: afrl_ppo::PpoConfig,
    pub method: MethodConfig,
}

/// The G1 task's own default of `ppo.symmetry`. The learner's generic default stays `none` (it
/// knows nothing of robots, and an env may have no mirror maps); the G1 has them, and the
/// mirrored twins halved its time to walk (median of 2 seeds 18.9 min against 33.5 min without,
/// `docs/results/training-speed.md`). A file or `--set` that names `ppo.symmetry` wins.
pub const TASK_SYMMETRY: afrl_ppo::Symmetry = afrl_ppo::Symmetry::Augment;

/// The G1 task's default of `env.domain_rand.buckets` on the plane. 16 blocks of robots each
/// draw one friction and one added mass and step one shared MuJoCo model, which made the env
/// 1.13–1.14 × as fast as per-robot models and copies (`docs/results/benchmarks.md`, session 8).
/// Two seeds walked in 7.2 and 8.2 min, and their actors kept their robots up under per-robot
/// draws and in Unitree's MJCF (`docs/results/training-speed.md`, session 16). On a terrain each
/// robot keeps its own model (its heightfield window lives in it), so buckets would only narrow
/// the draws there: the default stays 0. The env's own default is 0; a file or `--set` that
/// names the key wins.
pub const TASK_PLANE_BUCKETS: usize = 16;

impl Default for ConfigFile {
    fn default() -> Self {
        let ppo = afrl_ppo::PpoConfig { symmetry: TASK_SYMMETRY, ..Default::default() };
        let mut env = afrl_sim::EnvConfig::default();
        env.domain_rand.buckets = TASK_PLANE_BUCKETS;
        Self { train: TrainConfig::default(), env, ppo, method: MethodConfig::default() }
    }
}

/// Fills in the task defaults that differ from the learner's and the env's where the document
/// leaves them out (after the `--set`s, so that `--set env.terrain.spec=...` decides the buckets).
/// Serde alone cannot: a `[ppo]` table that is present takes its missing keys from
/// `PpoConfig::default()`, not from `ConfigFile::default()`.
fn apply_task_defaults(doc: &mut toml::Table) {
    let ppo = doc.entry("ppo").or_insert_with(|| toml::Value::Table(toml::Table::new()));
    // Not a table: left for the schema check to report.
    if let Some(t) = ppo.as_table_mut() {
        if !t.contains_key("symmetry") {
            let name = toml::Value::try_from(TASK_SYMMETRY).expect("a symmetry serializes as a string");
            t.insert("symmetry".into(), name);
        }
    }
    // Buckets on the plane only; the spec as the sets left it (the env's default is the plane).
    // A spec that does not parse is left for the schema check to report.
    let spec = doc.get("env").and_then(|e| e.get("terrain")).and_then(|t| t.get("spec")).map_or(Some("plane"), |v| v.as_str());
    if spec.and_then(|s| s.parse::<afrl_terrain::TerrainSpec>().ok()) == Some(afrl_terrain::TerrainSpec::Plane) {
        let env = doc.entry("env").or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let Some(dr) = env.as_table_mut().map(|e| e.entry("domain_rand").or_insert_with(|| toml::Value::Table(toml::Table::new()))) {
            if let Some(dr) = dr.as_table_mut() {
                dr.entry("buckets").or_insert(toml::Value::Integer(TASK_PLANE_BUCKETS as i64));
            }
        }
    }
}

/// The AF-RL method's parts (paper section 3): `[method.supervisor]` and
/// `[method.terrain_controller]`.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct MethodConfig {
    pub supervisor: afrl_method::SupervisorConfig,
    pub terrain_controller: afrl_method::TerrainControllerConfig,
}

/// The run itself: how many robots, how long, where to write.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Robots simulated in parallel (rsl_rl's num_envs). The public G1 setup uses 4096 on a GPU.
    /// afrl's CPU default is 512 since session 15: with the mirrored twins (the G1 task's
    /// default symmetry) each update still sees 1024 robots' worth of trajectories, updates come
    /// twice as often per transition as at 1024, and the flat task walked in a median of 12.0 min
    /// against 18.0 min at 1024 (docs/results/training-speed.md).
    pub num_robots: usize,
    /// PPO iterations to run (in total, counting those before a resume).
    pub iterations: u64,
    /// Seed of the environment (the learner's is `ppo.seed`).
    pub seed: u64,
    /// Write a checkpoint every this many iterations (and at the end, and on Ctrl-C).
    pub save_interval: u64,
    /// Directory under which `runs/NAME/` is created.
    pub runs_dir: String,
    /// Checkpoints to keep besides the latest (0 = keep all).
    pub keep_checkpoints: usize,
    /// Evaluation during training.
    pub eval: EvalConfig,
}

/// `[train.eval]`: every `interval` iterations a held-out set of nominal robots runs the
/// evaluation criterion with the deterministic policy on each terrain; logged as
/// `Eval/<terrain>/*` next to the iteration's wall time and transitions.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Iterations between evaluations (0: off).
    pub interval: u64,
    pub robots: usize,
    pub seconds: f64,
    /// vx, vy, wz (m/s, m/s, rad/s).
    pub command: [f64; 3],
    /// Terrain specs to evaluate on (e.g. "plane", "stairs:0.15").
    pub terrains: Vec<String>,
    /// Seed of the evaluation robots' reset noise (the same every time, so evaluations compare).
    pub seed: u64,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self { interval: 0, robots: 20, seconds: 20.0, command: [0.5, 0.0, 0.0], terrains: vec!["plane".into()], seed: 12345 }
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self { num_robots: 512, iterations: 1500, seed: 1, save_interval: 50, runs_dir: "runs".into(), keep_checkpoints: 0, eval: EvalConfig::default() }
    }
}

impl TrainConfig {
    /// Keys relative to `[train]`.
    pub fn validate(&self) -> Result<(), afrl_validate::ConfigError> {
        use afrl_validate::{at_least_one, positive, require, ConfigError};
        require((1..=1 << 20).contains(&self.num_robots), "num_robots", self.num_robots, "must be in 1..=1048576")?;
        at_least_one("save_interval", self.save_interval as usize)?;
        let e = &self.eval;
        if e.interval > 0 {
            let within = |r: Result<(), ConfigError>| r.map_err(|err| err.within("eval"));
            within(at_least_one("robots", e.robots))?;
            within(positive("seconds", e.seconds))?;
            within(require(e.command.iter().all(|c| c.is_finite()), "command", format!("{:?}", e.command), "must be finite"))?;
            within(require(!e.terrains.is_empty(), "terrains", "[]", "name at least one terrain"))?;
            for t in &e.terrains {
                if let Err(err) = t.parse::<afrl_terrain::TerrainSpec>() {
                    return Err(ConfigError::new("terrains", format!("[.., {t:?}, ..]"), err.reason).within("eval"));
                }
            }
        }
        Ok(())
    }
}

/// Applies `--set key=value` overrides (dotted paths into the TOML document; the value is read as
/// TOML, and as a string if that fails) before the document is checked against the schema.
pub fn apply_sets(doc: &mut toml::Table, sets: &[String]) -> Result<()> {
    for s in sets {
        let (key, raw) = s.split_once('=').with_context(|| format!("--set `{s}`: expected KEY=VALUE"))?;
        let key = key.trim();
        let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
            Ok(mut t) => t.remove("v").unwrap(),
            Err(_) => toml::Value::String(raw.to_string()),
        };
        let parts: Vec<&str> = key.split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            anyhow::bail!("--set `{s}`: empty key segment");
        }
        let mut table = &mut *doc;
        for p in &parts[..parts.len() - 1] {
            let entry = table.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = entry.as_table_mut().with_context(|| format!("--set `{s}`: `{p}` is not a table"))?;
        }
        table.insert(parts[parts.len() - 1].to_string(), value);
    }
    Ok(())
}

impl ConfigFile {
    /// Every table checks its own keys; this adds each table's name, so errors name the path
    /// as written in the file (`env.domain_rand.friction_range`, `ppo.gamma`, ...).
    pub fn validate(&self) -> Result<()> {
        use afrl_method::{SupervisorError, TerrainControllerError};
        self.env.validate().map_err(|e| e.within("env"))?;
        let ppo = |e: afrl_ppo::PpoError| match e {
            afrl_ppo::PpoError::Config(c) => anyhow::Error::new(c.within("ppo")),
            other => other.into(),
        };
        self.ppo.validate_for(self.train.num_robots).map_err(ppo)?;
        self.train.validate().map_err(|e| e.within("train"))?;
        self.method.supervisor.validate().map_err(|e| match e {
            SupervisorError::Config(c) => anyhow::Error::new(c.within("method.supervisor")),
            other => other.into(),
        })?;
        let sup = &self.method.supervisor;
        if sup.enabled && sup.start_on_plateau && self.train.eval.interval == 0 {
            anyhow::bail!(
                "method.supervisor.start_on_plateau = true reads the plateau from the in-training evaluation, but train.eval.interval = 0 turns it off; set train.eval.interval (e.g. 25)"
            );
        }
        self.method.terrain_controller.validate().map_err(|e| match e {
            TerrainControllerError::Config(c) => anyhow::Error::new(c.within("method.terrain_controller")),
            other => other.into(),
        })?;
        Ok(())
    }
}

/// Reads a config file (or the defaults), applies overrides, checks every table.
pub fn load_with_sets(path: Option<&Path>, sets: &[String]) -> Result<ConfigFile> {
    load_impl(path, sets, true)
}

/// A run's own `config.toml` (`train --resume`). It was written with every key of its day, so a
/// key it lacks was added after the run started and takes the env's or the learner's own
/// default, which is what the run used, not a newer G1 task default (`ppo.symmetry`,
/// `env.domain_rand.buckets`).
pub fn load_saved_run(path: &Path, sets: &[String]) -> Result<ConfigFile> {
    load_impl(Some(path), sets, false)
}

/// `--config PATH` of `afrl train`: a run directory's own `config.toml` (beside its
/// `checkpoints/`) is read as `load_saved_run` reads it, so that a resume, a fork or a new run
/// from another run's config keeps what that run used; any other file as `load_with_sets`.
pub fn load_train_config(path: Option<&Path>, sets: &[String]) -> Result<ConfigFile> {
    match path {
        Some(p) if p.file_name().is_some_and(|n| n == "config.toml") && p.parent().is_some_and(|d| d.join("checkpoints").is_dir()) => load_saved_run(p, sets),
        _ => load_with_sets(path, sets),
    }
}

fn load_impl(path: Option<&Path>, sets: &[String], task_defaults: bool) -> Result<ConfigFile> {
    let mut doc: toml::Table = match path {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("cannot read config file {}", p.display()))?;
            parse_toml(&text).with_context(|| format!("in config file {}", p.display()))?
        }
        None => toml::Table::new(),
    };
    apply_sets(&mut doc, sets)?;
    if task_defaults {
        apply_task_defaults(&mut doc);
    } else {
        // A table left out takes the env's and the learner's own defaults, not
        // `ConfigFile::default()`'s task defaults.
        for t in ["env", "ppo"] {
            doc.entry(t).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        }
    }
    let where_ = || path.map_or("in the built-in config".to_string(), |p| format!("in config file {}", p.display()));
    let cfg: ConfigFile = toml::Value::Table(doc).try_into().map_err(|e: toml::de::Error| anyhow::anyhow!("{}", e.to_string().trim_end())).with_context(where_)?;
    cfg.validate().with_context(where_)?;
    Ok(cfg)
}

pub fn parse_toml<T: DeserializeOwned>(text: &str) -> Result<T> {
    toml::from_str(text).map_err(|e| anyhow::anyhow!("{}", e.to_string().trim_end()))
}

/// Loads a config file (or the defaults) and checks every value.
#[cfg(test)]
pub fn load(path: Option<&Path>) -> Result<ConfigFile> {
    load_with_sets(path, &[])
}

/// The env config of a file (or the built-in one) for commands that do not train (`play`,
/// `eval`, `bench env`, `terrain`): keys the file leaves out take the env's own defaults, not the
/// G1 task's training defaults (`TASK_PLANE_BUCKETS`), so `afrl bench env` keeps comparing
/// against one model per robot unless asked (`--shared-buckets`).
pub fn env_config(path: Option<&Path>) -> Result<afrl_sim::EnvConfig> {
    Ok(load_impl(path, &[], false)?.env)
}

#[cfg(test)]
mod tests {
    use super::*;
    use afrl_ppo::Symmetry;

    fn load_text(text: &str, sets: &[&str]) -> Result<ConfigFile> {
        let dir = std::env::temp_dir().join(format!("afrl-config-test-{}-{}", std::process::id(), text.len()));
        std::fs::create_dir_all(&dir)?;
        let path = dir.join("c.toml");
        std::fs::write(&path, text)?;
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let cfg = load_with_sets(Some(&path), &sets);
        std::fs::remove_dir_all(&dir)?;
        cfg
    }

    #[test]
    fn the_g1_task_defaults_to_512_robots_and_the_mirrored_twins_unless_a_file_or_set_names_them() {
        assert_eq!(load(None).unwrap().ppo.symmetry, Symmetry::Augment);
        assert_eq!(load(None).unwrap().train.num_robots, 512);
        assert_eq!(ConfigFile::default().ppo.symmetry, Symmetry::Augment);
        // A [ppo] table without the key still gets the task's default, not the learner's.
        assert_eq!(load_text("[ppo]\ngamma = 0.98\n", &[]).unwrap().ppo.symmetry, Symmetry::Augment);
        assert_eq!(load_text("[ppo]\nsymmetry = \"none\"\n", &[]).unwrap().ppo.symmetry, Symmetry::None);
        assert_eq!(load_text("[ppo]\nsymmetry = \"none\"\n", &["ppo.symmetry=mirror-loss"]).unwrap().ppo.symmetry, Symmetry::MirrorLoss);
        assert_eq!(load_with_sets(None, &["ppo.symmetry=none".into()]).unwrap().ppo.symmetry, Symmetry::None);
        // The learner's own default is unchanged.
        assert_eq!(afrl_ppo::PpoConfig::default().symmetry, Symmetry::None);
        // A bad value is still reported by the schema, with the key.
        let e = format!("{:#}", load_text("ppo = 3\n", &[]).unwrap_err());
        assert!(e.contains("ppo"), "{e}");
    }

    #[test]
    fn the_g1_task_shares_16_bucket_models_on_the_plane_and_none_on_a_terrain() {
        assert_eq!(load(None).unwrap().env.domain_rand.buckets, TASK_PLANE_BUCKETS);
        assert_eq!(ConfigFile::default().env.domain_rand.buckets, TASK_PLANE_BUCKETS);
        assert_eq!(load_text("[env.domain_rand]\npush_robots = false\n", &[]).unwrap().env.domain_rand.buckets, TASK_PLANE_BUCKETS);
        // A terrain, from the file or from a --set, keeps every robot's own draw.
        assert_eq!(load_text("[env.terrain]\nspec = \"grid\"\n", &[]).unwrap().env.domain_rand.buckets, 0);
        assert_eq!(load_with_sets(None, &["env.terrain.spec=stairs:0.1".into()]).unwrap().env.domain_rand.buckets, 0);
        assert_eq!(load_with_sets(None, &["env.terrain.spec=flat".into()]).unwrap().env.domain_rand.buckets, 0);
        // Named, the key wins either way.
        assert_eq!(load_text("[env.domain_rand]\nbuckets = 0\n", &[]).unwrap().env.domain_rand.buckets, 0);
        assert_eq!(load_with_sets(None, &["env.domain_rand.buckets=4".into()]).unwrap().env.domain_rand.buckets, 4);
        assert_eq!(load_text("[env.terrain]\nspec = \"grid\"\n", &["env.domain_rand.buckets=8"]).unwrap().env.domain_rand.buckets, 8);
        // The env's own default is unchanged.
        assert_eq!(afrl_sim::EnvConfig::default().domain_rand.buckets, 0);
    }

    #[test]
    fn a_saved_run_config_without_newer_keys_keeps_what_the_run_used() {
        let dir = std::env::temp_dir().join(format!("afrl-config-test-saved-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("config.toml");
        std::fs::write(&path, "[train]\nnum_robots = 64\n").unwrap();
        let cfg = load_saved_run(&path, &[]).unwrap();
        assert_eq!((cfg.ppo.symmetry, cfg.env.domain_rand.buckets, cfg.train.num_robots), (Symmetry::None, 0, 64));
        let cfg = load_saved_run(&path, &["ppo.symmetry=mirror-loss".into()]).unwrap();
        assert_eq!(cfg.ppo.symmetry, Symmetry::MirrorLoss);
        // The same file as a new run's config gets the task's defaults, unless it is a run
        // directory's own config.
        let cfg = load(Some(&path)).unwrap();
        assert_eq!((cfg.ppo.symmetry, cfg.env.domain_rand.buckets), (Symmetry::Augment, TASK_PLANE_BUCKETS));
        let cfg = load_train_config(Some(&path), &[]).unwrap();
        assert_eq!((cfg.ppo.symmetry, cfg.env.domain_rand.buckets), (Symmetry::Augment, TASK_PLANE_BUCKETS));
        std::fs::create_dir_all(dir.join("checkpoints")).unwrap();
        let cfg = load_train_config(Some(&path), &[]).unwrap();
        assert_eq!((cfg.ppo.symmetry, cfg.env.domain_rand.buckets), (Symmetry::None, 0));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn every_shipped_config_pins_symmetry_robots_and_buckets_as_its_recorded_runs_used() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        let mut n = 0;
        for sub in ["", "ablation", "ablation-fork", "af-rl"] {
            for e in std::fs::read_dir(root.join(sub)).unwrap().flatten() {
                let p = e.path();
                if p.extension().is_some_and(|x| x == "toml") {
                    let text = std::fs::read_to_string(&p).unwrap();
                    assert!(text.lines().any(|l| l.trim_start().starts_with("symmetry")), "{} leaves ppo.symmetry to the task default", p.display());
                    assert!(text.lines().any(|l| l.trim_start().starts_with("num_robots")), "{} leaves train.num_robots to the default", p.display());
                    let cfg = load(Some(&p)).unwrap_or_else(|e| panic!("{}: {e:#}", p.display()));
                    // The plateau recipe's runs (sessions 24-25) trained with the task default of
                    // 512 robots; every older config's runs used 1024.
                    let recorded = if p.ends_with("g1-flat-plateau.toml") { 512 } else { 1024 };
                    assert_eq!(cfg.train.num_robots, recorded, "{}", p.display());
                    if matches!(cfg.env.terrain.parsed_spec(), Ok(afrl_terrain::TerrainSpec::Plane)) {
                        assert!(text.lines().any(|l| l.trim_start().starts_with("buckets")), "{} leaves env.domain_rand.buckets to the task default", p.display());
                    }
                    n += 1;
                }
            }
        }
        assert!(n >= 20, "found only {n} configs");
    }
}
