//! Fault campaigns (`handover sweep`): one scenario, prepared once, run many times — every
//! fault cell × seed × test × speed factor — with random shifts of the person, one CSV row
//! per run.
//!
//! # The spec ([`CampaignSpec`], TOML, unknown keys are errors)
//! ```toml
//! scenario = "embedded"                # "embedded" (the paper protocol) or a scenario TOML
//!                                      # file, relative to the spec file's folder
//! seeds = { start = 0, count = 20 }    # campaign seeds start, start + 1, …, start + count − 1
//! tests = []                           # names of the scenario's tests to run, in this
//!                                      # order; empty = every test, in scenario order
//! speed_factors = []                   # speed factors on T (> 0); empty = the scenario's
//!
//! [random]                             # per-placement random shift of the person (uniform)
//! person_offset_m = [0.05, 0.05]       # ± x, y half-ranges (m), each in [0, 0.2]
//! meeting_point_offset_m = 0.03        # ± half-range on each of x, y, z (m), in [0, 0.2]
//!
//! [[cells]]                            # one fault cell each, at least one
//! name = "none"                        # unique, non-empty, no `/` or `\`
//! [[cells]]
//! name = "blind_b"
//! [cells.faults.sensor_b]              # the scenario's `[faults]` keys
//! blind = true                         # (`handover_perception::faults`)
//! ```
//!
//! | key | unit | bounds, default |
//! |---|---|---|
//! | `scenario` | — | `"embedded"` (default) or a path |
//! | `seeds.start`, `seeds.count` | — | u64; `count` ≥ 1, `start + count − 1` ≤ 2⁶⁴ − 1; default `{ start = 0, count = 1 }` |
//! | `tests` | — | names of tests of the scenario, unique; default `[]` (all) |
//! | `speed_factors` | × T | finite, in [0.1, 10] (`handover_core::bounds`), unique; default `[]` (the scenario's) |
//! | `cells[i].name` | — | unique, non-empty, no path separator |
//! | `cells[i].faults.sensor_a`, `.sensor_b` | — | [`crate::FaultsConfig`]; default: no fault |
//! | `random.person_offset_m` | m | `[x, y]`, each finite in [0, [`MAX_OFFSET_M`]]; default `[0, 0]` |
//! | `random.meeting_point_offset_m` | m | finite in [0, [`MAX_OFFSET_M`]]; default 0 |
//!
//! At most [`MAX_CAMPAIGN_CASES`] cases.
//!
//! # Cases and their order
//! A case is one run (one test at one speed factor) of the scenario. The cases are nested
//! cells (outermost) × seeds × tests × speed factors (innermost), each in spec order; case
//! `k` (0-based) is
//! `k = ((cell · n_seeds + seed_index) · n_tests + test_index) · n_speeds + speed_index`.
//! `--shard i/n` (1-based `i`) runs the cases with `k mod n = i − 1`.
//!
//! Each case runs the scenario with
//! - the cell's faults **instead of** the scenario's own `[faults]` (a cell without faults
//!   is the fault-free baseline); a cell's `calibration_error` is applied to the sensor poses
//!   the start-up calibration estimated, as `handover run` does;
//! - the case's run seed (sensor noise and the fault injectors' draws);
//! - the person shifted rigidly by `d = (person_dx + mp_dx, person_dy + mp_dy, mp_dz)`:
//!   the recording's placement `world_from_recording` (or the whole synthetic body and its
//!   hand path) is translated by `d`, so the hand ends on the nominal meeting point + `d`.
//!   `person_d*` is drawn in `±random.person_offset_m`, `mp_d*` in
//!   `±random.meeting_point_offset_m` on each axis. The robot's workspace (V_OS, the
//!   meeting spheres V_MP, R_H) does not move: the robot is not told of the shift, and a hand
//!   ending outside its V_MP is a run without a hand-over.
//!
//! # Seeds
//! The scenario is prepared once ([`crate::prepare`], with the scenario's own seed: the
//! sensors are calibrated once and every case uses that calibration). Per case, a
//! SplitMix64 chain mixes the scenario seed, the campaign seed and the test's name into the
//! *placement key*; the random shift is drawn from `ChaCha8Rng` seeded by the placement key
//! (five uniform numbers, always all five, in the order person x, y, meeting point x, y, z),
//! and the run seed mixes the placement key with the speed factor. Neither depends on the
//! cell, the case index or the other entries of the spec: every cell of a seed sees the same
//! person at the same place with the same sensor noise (a paired comparison of the faults),
//! every speed of a seed and test the same shift, and a case gives the same row in any spec
//! that contains it, on any thread count and in any shard.
//!
//! # Outputs
//! [`runs_csv`] writes one row per case ([`RUNS_CSV_COLUMNS`], [`CaseRow`]), in case order,
//! with no wall-clock column: the same spec gives byte-identical rows. Numbers are written
//! in Rust's shortest round-trip form, an absent value (no hand-over) as an empty field;
//! [`parse_runs_csv`] reads them back exactly, so shards merge into the unsharded file.
//! [`campaign_summary`] summarises the rows per cell and overall ([`CampaignSummary`],
//! [`summary_csv`]).

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::Path;

use handover_core::Vector3;
use handover_perception::PerceptionError;
use handover_results::RunResult;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::experiment::{PreparedExperiment, RunPlan, RunVariant};
use crate::human::HumanMotion;
use crate::pipeline::SensorRig;
use crate::prepare::prepare_from;
use crate::scenario::{FaultsConfig, Scenario, Sensing};

/// Most cases in one campaign.
pub const MAX_CAMPAIGN_CASES: u64 = 1_000_000;

/// Largest half-range of a random offset (m).
pub const MAX_OFFSET_M: f64 = 0.2;

/// Salt of the placement-key chain.
const PLACEMENT_SALT: u64 = 0xCA4F_A167_0000_0001;
/// Salt of the offsets' stream.
const OFFSET_SALT: u64 = 0x0FF5_E700_0000_0002;

/// The campaign seeds: `start, start + 1, …, start + count − 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeedRange {
    /// First seed.
    pub start: u64,
    /// Number of seeds, ≥ 1.
    pub count: u64,
}

impl Default for SeedRange {
    fn default() -> Self {
        Self { start: 0, count: 1 }
    }
}

/// One fault cell: a name and the faults injected into each sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellSpec {
    /// Unique, non-empty name without a path separator.
    pub name: String,
    /// The faults (replace the scenario's `[faults]`); default: none (the baseline).
    #[serde(default)]
    pub faults: FaultsConfig,
}

/// The random shift of the person per placement (uniform in ± each half-range).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomSpec {
    /// Half-ranges (m) of the x and y shift of the person together with the point their
    /// hand ends on; each in [0, [`MAX_OFFSET_M`]].
    pub person_offset_m: [f64; 2],
    /// Half-range (m) of the shift of the meeting point (where the hand ends) on each axis
    /// x, y, z; the person's placement follows. In [0, [`MAX_OFFSET_M`]].
    pub meeting_point_offset_m: f64,
}

/// A campaign spec (module docs): which scenario, seeds, tests, speeds, fault cells and
/// random shifts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignSpec {
    /// `"embedded"` or a scenario file, relative to the spec file's folder.
    #[serde(default = "embedded_name")]
    pub scenario: String,
    /// The campaign seeds.
    #[serde(default)]
    pub seeds: SeedRange,
    /// Names of the tests to run (empty: all of the scenario's).
    #[serde(default)]
    pub tests: Vec<String>,
    /// Speed factors on T (empty: the scenario's).
    #[serde(default)]
    pub speed_factors: Vec<f64>,
    /// The random shift of the person.
    #[serde(default)]
    pub random: RandomSpec,
    /// The fault cells, at least one.
    pub cells: Vec<CellSpec>,
    /// Where the spec came from (the file named in errors; set by
    /// [`CampaignSpec::from_toml_str`], not a key of the file).
    #[serde(skip)]
    pub origin: String,
}

fn embedded_name() -> String {
    "embedded".into()
}

fn spec_err(origin: &str, key: &str, why: impl std::fmt::Display) -> SimError {
    SimError::Spec {
        origin: if origin.is_empty() {
            "(unnamed)".into()
        } else {
            origin.to_owned()
        },
        reason: format!("{key}: {why}"),
    }
}

impl CampaignSpec {
    /// Every file this spec reads, each with the key that names it: `scenario` (a file, not
    /// `embedded`) and, if that file can be read and parsed, the scenario's own inputs
    /// ([`Scenario::input_paths`], keys prefixed `scenario: `). Relative paths are resolved
    /// against `base_dir` (the spec file's folder). A scenario that cannot be read is
    /// reported later, by [`Campaign::new`].
    pub fn input_paths(&self, base_dir: Option<&Path>) -> Vec<(String, std::path::PathBuf)> {
        if self.scenario == "embedded" {
            return Vec::new();
        }
        let path = match base_dir {
            Some(d) if Path::new(&self.scenario).is_relative() => d.join(&self.scenario),
            _ => Path::new(&self.scenario).to_path_buf(),
        };
        let mut out = vec![("scenario".to_owned(), path.clone())];
        if let Ok(text) = std::fs::read_to_string(&path)
            && let Ok(s) = Scenario::from_toml_str(&text, &path.display().to_string())
        {
            out.extend(
                s.input_paths(path.parent())
                    .into_iter()
                    .map(|(k, p)| (format!("scenario: {k}"), p)),
            );
        }
        out
    }

    /// Parses and validates a spec from TOML text; `origin` (the file) is named in errors
    /// and kept in [`CampaignSpec::origin`].
    ///
    /// # Errors
    /// [`SimError::SpecToml`] (unknown key, wrong type) or [`SimError::Spec`] (a bad
    /// value), naming `origin` and the offending key.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, SimError> {
        let mut spec: CampaignSpec = toml::from_str(text).map_err(|e| SimError::SpecToml {
            origin: origin.to_owned(),
            source: Box::new(e),
        })?;
        spec.origin = origin.to_owned();
        spec.validate()?;
        Ok(spec)
    }

    /// The spec as TOML text (without [`CampaignSpec::origin`]).
    ///
    /// # Errors
    /// [`SimError::Spec`] if a value cannot be written as TOML (not expected).
    pub fn to_toml_string(&self) -> Result<String, SimError> {
        toml::to_string(self).map_err(|e| spec_err(&self.origin, "(spec)", e))
    }

    /// Checks every value against the bounds of the module docs (the tests' names and the
    /// full case count are checked against the scenario by [`Campaign::new`]).
    ///
    /// # Errors
    /// [`SimError::Spec`] naming the key and the reason.
    pub fn validate(&self) -> Result<(), SimError> {
        let o = self.origin.as_str();
        if self.scenario.trim().is_empty() {
            return Err(spec_err(
                o,
                "scenario",
                "must be \"embedded\" or a path to a scenario file",
            ));
        }
        if self.seeds.count == 0 {
            return Err(spec_err(o, "seeds.count", "must be ≥ 1, got 0"));
        }
        if self.seeds.start.checked_add(self.seeds.count - 1).is_none() {
            return Err(spec_err(
                o,
                "seeds",
                format!(
                    "start + count − 1 must fit in 64 bits (start {}, count {})",
                    self.seeds.start, self.seeds.count
                ),
            ));
        }
        let mut names = BTreeSet::new();
        for (i, t) in self.tests.iter().enumerate() {
            if t.is_empty() || !names.insert(t.as_str()) {
                return Err(spec_err(
                    o,
                    &format!("tests[{i}]"),
                    format!("'{t}' must be non-empty and unique"),
                ));
            }
        }
        for (i, f) in self.speed_factors.iter().enumerate() {
            // The scenario's range of a speed factor (`handover_core::bounds`).
            if let Err(e) =
                handover_core::bounds::check("speed_factors[]", &format!("speed_factors[{i}]"), *f)
            {
                return Err(SimError::Spec {
                    origin: o.to_owned(),
                    reason: e.to_string(),
                });
            }
            if self.speed_factors[..i].contains(f) {
                return Err(spec_err(
                    o,
                    &format!("speed_factors[{i}]"),
                    format!("{f} is listed twice"),
                ));
            }
        }
        let r = &self.random;
        for (key, v) in [
            ("random.person_offset_m[0]", r.person_offset_m[0]),
            ("random.person_offset_m[1]", r.person_offset_m[1]),
            ("random.meeting_point_offset_m", r.meeting_point_offset_m),
        ] {
            if !(v.is_finite() && (0.0..=MAX_OFFSET_M).contains(&v)) {
                return Err(spec_err(
                    o,
                    key,
                    format!("must be finite and in [0, {MAX_OFFSET_M}] m, got {v}"),
                ));
            }
        }
        if self.cells.is_empty() {
            return Err(spec_err(
                o,
                "cells",
                "at least one [[cells]] is needed (a cell without faults is the baseline)",
            ));
        }
        let mut cells = BTreeSet::new();
        for (i, c) in self.cells.iter().enumerate() {
            if c.name.is_empty() || c.name.contains(['/', '\\']) || !cells.insert(c.name.as_str()) {
                return Err(spec_err(
                    o,
                    &format!("cells[{i}].name"),
                    format!(
                        "'{}' must be non-empty, unique and contain no path separator",
                        c.name
                    ),
                ));
            }
            for s in 0..2 {
                let (sensor, f) = c.faults.sensor(s);
                if let Err(e) = f.validate(sensor) {
                    let reason = match e {
                        PerceptionError::Config { reason } => reason,
                        other => other.to_string(),
                    };
                    return Err(SimError::Spec {
                        origin: o.to_owned(),
                        reason: format!("cells[{i}] ('{}'): {reason}", c.name),
                    });
                }
            }
        }
        // A lower bound of the case count (empty lists count 1); the exact count is checked
        // against the scenario by `Campaign::new`.
        let lower = (self.cells.len() as u128)
            * u128::from(self.seeds.count)
            * (self.tests.len().max(1) as u128)
            * (self.speed_factors.len().max(1) as u128);
        if lower > u128::from(MAX_CAMPAIGN_CASES) {
            return Err(spec_err(
                o,
                "seeds.count",
                format!(
                    "cells × seeds × tests × speeds is at least {lower} cases, at most {MAX_CAMPAIGN_CASES} are allowed"
                ),
            ));
        }
        Ok(())
    }

    /// The number of cases of this spec (cells × seeds × tests × speeds), loading the
    /// scenario (relative to `base_dir`) but not preparing it: what `--dry-run` prints.
    ///
    /// # Errors
    /// As [`Campaign::new`], for everything but preparing.
    pub fn count_cases(&self, base_dir: Option<&Path>) -> Result<usize, SimError> {
        self.resolve(base_dir).map(|(_, _, n, _)| n)
    }

    /// Validates the spec, loads its scenario, selects its tests and speed factors and
    /// checks the case count: the scenario, its folder and the count.
    fn resolve(
        &self,
        base_dir: Option<&Path>,
    ) -> Result<(Scenario, Option<std::path::PathBuf>, usize, String), SimError> {
        self.validate()?;
        let o = self.origin.clone();
        let (mut scenario, scenario_dir, scenario_origin) = if self.scenario == "embedded" {
            (
                Scenario::paper_protocol(),
                None,
                "embedded default".to_owned(),
            )
        } else {
            let path = match base_dir {
                Some(d) if Path::new(&self.scenario).is_relative() => d.join(&self.scenario),
                _ => Path::new(&self.scenario).to_path_buf(),
            };
            let text = std::fs::read_to_string(&path).map_err(|e| {
                spec_err(
                    &o,
                    "scenario",
                    format!("cannot read {}: {e}", path.display()),
                )
            })?;
            let s = Scenario::from_toml_str(&text, &path.display().to_string())?;
            (
                s,
                path.parent().map(Path::to_path_buf),
                path.display().to_string(),
            )
        };
        if !self.tests.is_empty() {
            let mut tests = Vec::with_capacity(self.tests.len());
            for (i, name) in self.tests.iter().enumerate() {
                let t = scenario
                    .tests
                    .iter()
                    .find(|t| &t.name == name)
                    .ok_or_else(|| {
                        let have: Vec<&str> =
                            scenario.tests.iter().map(|t| t.name.as_str()).collect();
                        spec_err(
                            &o,
                            &format!("tests[{i}]"),
                            format!(
                                "scenario '{}' has no test named '{name}' (it has: {})",
                                scenario.name,
                                have.join(", ")
                            ),
                        )
                    })?;
                tests.push(t.clone());
            }
            scenario.tests = tests;
        }
        if !self.speed_factors.is_empty() {
            scenario.speed_factors = self.speed_factors.clone();
        }
        if scenario.sensing == Sensing::Ideal
            && let Some(i) = self.cells.iter().position(|c| !c.faults.is_empty())
        {
            return Err(spec_err(
                &o,
                &format!("cells[{i}].faults"),
                "the scenario uses ideal sensing (no sensors to fault)",
            ));
        }
        let n_tests = scenario.tests.len();
        let n_speeds = scenario.speed_factors.len();
        let count = (self.cells.len() as u128)
            * u128::from(self.seeds.count)
            * (n_tests as u128)
            * (n_speeds as u128);
        if count > u128::from(MAX_CAMPAIGN_CASES) {
            return Err(spec_err(
                &o,
                "seeds.count",
                format!(
                    "{} cells × {} seeds × {n_tests} tests × {n_speeds} speeds = {count} cases, at most {MAX_CAMPAIGN_CASES} are allowed",
                    self.cells.len(),
                    self.seeds.count
                ),
            ));
        }
        Ok((scenario, scenario_dir, count as usize, scenario_origin))
    }
}

/// One case of a campaign: which cell, seed, test and speed, and its random shift.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// Case index `k` (module docs).
    pub index: usize,
    /// Index of the cell in the spec.
    pub cell: usize,
    /// The campaign seed.
    pub seed: u64,
    /// Index of the test in the campaign's tests (`Campaign::prepared().scenario.tests`).
    pub test: usize,
    /// Index of the speed factor in the campaign's speed factors.
    pub speed: usize,
    /// Shift of the person and their meeting point together (m, world x, y).
    pub person_offset_m: [f64; 2],
    /// Shift of the meeting point (m, world x, y, z); the person follows.
    pub meeting_point_offset_m: [f64; 3],
    /// The run's seed (sensor noise, fault injectors).
    pub run_seed: u64,
}

impl Case {
    /// The total rigid shift of the person (m, world):
    /// `(person_dx + mp_dx, person_dy + mp_dy, mp_dz)`.
    pub fn total_offset_m(&self) -> Vector3 {
        Vector3::new(
            self.person_offset_m[0] + self.meeting_point_offset_m[0],
            self.person_offset_m[1] + self.meeting_point_offset_m[1],
            self.meeting_point_offset_m[2],
        )
    }
}

/// A cell prepared once: its faults and the sensors with its calibration error.
#[derive(Debug)]
struct PreparedCell {
    faults: FaultsConfig,
    rig: Option<SensorRig>,
}

/// A campaign, prepared once ([`Campaign::new`]); [`Campaign::run`] runs its cases.
#[derive(Debug)]
pub struct Campaign {
    spec: CampaignSpec,
    prepared: PreparedExperiment,
    cells: Vec<PreparedCell>,
    /// The person's motion per test and speed (`test · n_speeds + speed`), before the shift.
    motions: Vec<HumanMotion>,
    /// FNV-1a hash of each test's name (a seed input).
    test_keys: Vec<u64>,
    cases: usize,
}

/// SplitMix64's output function of `z` (one step).
fn splitmix64(z: u64) -> u64 {
    let mut z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Mixes `b` into the key `a`.
fn mix(a: u64, b: u64) -> u64 {
    splitmix64(a ^ splitmix64(b))
}

fn fnv1a(s: &str) -> u64 {
    s.bytes().fold(0xCBF2_9CE4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01B3)
    })
}

/// A uniform draw in `[−half, half)`; exactly 0 (not −0) for a zero range.
fn uniform(rng: &mut ChaCha8Rng, half: f64) -> f64 {
    let u: f64 = rng.random();
    if half == 0.0 {
        0.0
    } else {
        half * (2.0 * u - 1.0)
    }
}

impl Campaign {
    /// Loads the spec's scenario (relative to `base_dir`, the spec file's folder), selects
    /// its tests and speed factors, checks the case count and prepares everything once: the
    /// scenario ([`crate::prepare`]: robot, calibration, recordings), each cell's sensor
    /// poses and the person's motion of every test at every speed.
    ///
    /// # Errors
    /// [`SimError::Spec`] for a bad spec (naming its file and key), and whatever
    /// [`crate::prepare`] or building a motion returns.
    pub fn new(spec: CampaignSpec, base_dir: Option<&Path>) -> Result<Self, SimError> {
        let (mut scenario, scenario_dir, count, scenario_origin) = spec.resolve(base_dir)?;
        let n_tests = scenario.tests.len();
        let n_speeds = scenario.speed_factors.len();
        // The cells' faults replace the scenario's: prepare without any, so the sensor poses
        // are the calibration's estimate, then apply each cell's calibration error to them.
        scenario.faults = FaultsConfig::default();
        let prepared = prepare_from(scenario, &scenario_origin, scenario_dir.as_deref())?;
        let cells = spec
            .cells
            .iter()
            .map(|c| PreparedCell {
                faults: c.faults.clone(),
                rig: prepared.rig.as_ref().map(|rig| {
                    let mut rig = rig.clone();
                    for i in 0..2 {
                        rig.world_from_sensor_used[i] = c
                            .faults
                            .sensor(i)
                            .1
                            .world_from_sensor_used(&rig.world_from_sensor_used[i]);
                    }
                    rig
                }),
            })
            .collect();
        let mut motions = Vec::with_capacity(n_tests * n_speeds);
        for test in 0..n_tests {
            for factor in 0..n_speeds {
                motions.push(prepared.motion(RunPlan { test, factor })?);
            }
        }
        let test_keys = prepared
            .scenario
            .tests
            .iter()
            .map(|t| fnv1a(&t.name))
            .collect();
        Ok(Self {
            cases: count,
            spec,
            prepared,
            cells,
            motions,
            test_keys,
        })
    }

    /// The number of cases (cells × seeds × tests × speeds).
    pub fn cases(&self) -> usize {
        self.cases
    }

    /// The spec.
    pub fn spec(&self) -> &CampaignSpec {
        &self.spec
    }

    /// The prepared scenario (its tests and speed factors are the campaign's, its own
    /// faults removed).
    pub fn prepared(&self) -> &PreparedExperiment {
        &self.prepared
    }

    fn n_tests(&self) -> usize {
        self.prepared.scenario.tests.len()
    }

    fn n_speeds(&self) -> usize {
        self.prepared.scenario.speed_factors.len()
    }

    /// Case `k` (module docs), or `None` if `k ≥ cases()`.
    pub fn case(&self, k: usize) -> Option<Case> {
        if k >= self.cases {
            return None;
        }
        let speed = k % self.n_speeds();
        let r = k / self.n_speeds();
        let test = r % self.n_tests();
        let r = r / self.n_tests();
        let seed_index = r % self.spec.seeds.count as usize;
        let cell = r / self.spec.seeds.count as usize;
        let seed = self.spec.seeds.start + seed_index as u64;
        let placement = mix(
            mix(mix(PLACEMENT_SALT, self.prepared.scenario.seed), seed),
            self.test_keys[test],
        );
        let mut rng = ChaCha8Rng::seed_from_u64(mix(placement, OFFSET_SALT));
        let rs = &self.spec.random;
        let px = uniform(&mut rng, rs.person_offset_m[0]);
        let py = uniform(&mut rng, rs.person_offset_m[1]);
        let mp = [(); 3].map(|_| uniform(&mut rng, rs.meeting_point_offset_m));
        let factor = self.prepared.scenario.speed_factors[speed];
        Some(Case {
            index: k,
            cell,
            seed,
            test,
            speed,
            person_offset_m: [px, py],
            meeting_point_offset_m: mp,
            run_seed: mix(placement, factor.to_bits()),
        })
    }

    fn case_or_err(&self, k: usize) -> Result<Case, SimError> {
        self.case(k).ok_or_else(|| {
            spec_err(
                &self.spec.origin,
                "case",
                format!("case {k} out of range ({} cases)", self.cases),
            )
        })
    }

    fn run_of(&self, case: &Case) -> Result<RunResult, SimError> {
        let cell = &self.cells[case.cell];
        let variant = RunVariant {
            seed: case.run_seed,
            faults: &cell.faults,
            rig: cell.rig.as_ref(),
            person_offset_m: case.total_offset_m(),
        };
        let plan = RunPlan {
            test: case.test,
            factor: case.speed,
        };
        let motion = &self.motions[case.test * self.n_speeds() + case.speed];
        self.prepared.run_variant(plan, motion, &variant)
    }

    /// Runs case `k` and returns its whole result (with the ticks).
    ///
    /// # Errors
    /// [`SimError::Spec`] if `k` is out of range, or the run's error.
    pub fn run_case(&self, k: usize) -> Result<RunResult, SimError> {
        self.run_of(&self.case_or_err(k)?)
    }

    /// Runs case `k` and returns its row (the run's ticks are dropped).
    ///
    /// # Errors
    /// As [`Campaign::run_case`].
    pub fn row(&self, k: usize) -> Result<CaseRow, SimError> {
        let case = self.case_or_err(k)?;
        let run = self.run_of(&case)?;
        Ok(CaseRow::new(&case, &self.spec.cells[case.cell].name, &run))
    }

    /// Runs every case, or with `shard = Some((i, n))` (1-based `i ≤ n`) only the cases
    /// with `k mod n = i − 1`, in parallel (rayon's current pool); the rows are in case
    /// order and do not depend on the thread count. `on_done` is called once per finished
    /// case (for a progress bar). Only the rows are kept: memory does not grow with the
    /// runs' ticks.
    ///
    /// # Errors
    /// [`SimError::Spec`] for a bad shard; otherwise the first run error, in case order.
    pub fn run(
        &self,
        shard: Option<(usize, usize)>,
        on_done: &(dyn Fn() + Sync),
    ) -> Result<Vec<CaseRow>, SimError> {
        let ks = self.shard_cases(shard)?;
        ks.par_iter()
            .map(|&k| {
                let r = self.row(k);
                on_done();
                r
            })
            .collect::<Vec<_>>()
            .into_iter()
            .collect()
    }

    /// The case indices of `shard` (all cases for `None`), in order.
    ///
    /// # Errors
    /// [`SimError::Spec`] unless `1 ≤ i ≤ n`.
    pub fn shard_cases(&self, shard: Option<(usize, usize)>) -> Result<Vec<usize>, SimError> {
        match shard {
            None => Ok((0..self.cases).collect()),
            Some((i, n)) if n >= 1 && (1..=n).contains(&i) => {
                Ok((i - 1..self.cases).step_by(n).collect())
            }
            Some((i, n)) => Err(SimError::Spec {
                origin: "shard".into(),
                reason: format!("shard {i}/{n}: needs 1 ≤ i ≤ n"),
            }),
        }
    }
}

/// One case's row of `runs.csv` ([`RUNS_CSV_COLUMNS`], in this field order). Every number
/// comes from the run's [`RunResult`] (its `metrics` and its truth-based `violations`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseRow {
    /// Case index `k`.
    pub case: usize,
    /// Cell name.
    pub cell: String,
    /// Campaign seed.
    pub seed: u64,
    /// Test name.
    pub test: String,
    /// The test's set (`recorded`, `minimum_jerk`).
    pub set: String,
    /// Speed factor on T.
    pub speed_factor: f64,
    /// x shift of the person and their meeting point (m).
    pub person_dx_m: f64,
    /// y shift of the person and their meeting point (m).
    pub person_dy_m: f64,
    /// x shift of the meeting point, the person following (m).
    pub mp_dx_m: f64,
    /// y shift of the meeting point (m).
    pub mp_dy_m: f64,
    /// z shift of the meeting point (m).
    pub mp_dz_m: f64,
    /// The hand-over happened.
    pub hand_over: bool,
    /// Hand-over time (s, run clock).
    pub hand_over_time_s: Option<f64>,
    /// Human's waiting time: hand-over − hand stop (s).
    pub waiting_time_s: Option<f64>,
    /// True hand–tool distance at the hand-over (m).
    pub true_hand_over_distance_m: Option<f64>,
    /// Sensed (fused hand) hand–tool distance at the hand-over (m).
    pub sensed_hand_over_distance_m: Option<f64>,
    /// Smallest true hand–tool distance over the run (m).
    pub min_true_hand_tool_distance_m: f64,
    /// Smallest true robot–body clearance over the run (m; +∞ without a body).
    pub min_true_body_distance_m: f64,
    /// Largest actual TCP speed (m/s).
    pub max_tcp_speed_m_s: f64,
    /// Largest stopping distance after the robot began braking (m).
    pub max_stopping_distance_m: f64,
    /// Ticks with a truth-based violation, all kinds
    /// (`handover_results::Violations::total`).
    pub violations: usize,
    /// Ticks whose true hand–tool distance was below `R_H − 20 mm`.
    pub hand_too_close: usize,
    /// Ticks whose true robot–body clearance was below the minimum.
    pub body_too_close: usize,
    /// Ticks whose actual TCP speed exceeded the cap by more than 1 %.
    pub tcp_speed_violations: usize,
    /// Ticks with a joint outside its position limits or faster than its speed limit
    /// (`joint_position + joint_speed`).
    pub joint_violations: usize,
    /// Why there was no hand-over (empty when there was).
    pub no_hand_over_reason: String,
    /// Ticks with a non-finite joint value.
    pub non_finite_violations: usize,
    /// The run's seed (sensor noise, fault injectors).
    pub run_seed: u64,
}

/// The columns of `runs.csv`, in order (the fields of [`CaseRow`]).
pub const RUNS_CSV_COLUMNS: [&str; 28] = [
    "case",
    "cell",
    "seed",
    "test",
    "set",
    "speed_factor",
    "person_dx_m",
    "person_dy_m",
    "mp_dx_m",
    "mp_dy_m",
    "mp_dz_m",
    "hand_over",
    "hand_over_time_s",
    "waiting_time_s",
    "true_hand_over_distance_m",
    "sensed_hand_over_distance_m",
    "min_true_hand_tool_distance_m",
    "min_true_body_distance_m",
    "max_tcp_speed_m_s",
    "max_stopping_distance_m",
    "violations",
    "hand_too_close",
    "body_too_close",
    "tcp_speed_violations",
    "joint_violations",
    "no_hand_over_reason",
    "non_finite_violations",
    "run_seed",
];

impl CaseRow {
    /// The row of `case` (of cell `cell`) from its run.
    pub fn new(case: &Case, cell: &str, run: &RunResult) -> Self {
        let m = &run.metrics;
        let v = &run.violations;
        Self {
            case: case.index,
            cell: cell.to_owned(),
            seed: case.seed,
            test: run.test.clone(),
            set: run.set.clone(),
            speed_factor: run.speed_factor,
            person_dx_m: case.person_offset_m[0],
            person_dy_m: case.person_offset_m[1],
            mp_dx_m: case.meeting_point_offset_m[0],
            mp_dy_m: case.meeting_point_offset_m[1],
            mp_dz_m: case.meeting_point_offset_m[2],
            hand_over: m.hand_over_time_s.is_some(),
            hand_over_time_s: m.hand_over_time_s,
            waiting_time_s: m.waiting_time_s,
            true_hand_over_distance_m: m.hand_over_distance_m,
            sensed_hand_over_distance_m: m.hand_over_sensed_distance_m,
            min_true_hand_tool_distance_m: m.min_hand_tool_distance_m,
            min_true_body_distance_m: m.min_true_body_distance_m,
            max_tcp_speed_m_s: m.max_tcp_speed_m_s,
            max_stopping_distance_m: m.max_stopping_distance_m,
            violations: v.total(),
            hand_too_close: v.hand_too_close,
            body_too_close: v.body_too_close,
            tcp_speed_violations: v.tcp_speed,
            joint_violations: v.joint_position + v.joint_speed,
            no_hand_over_reason: m.no_hand_over_reason.clone(),
            non_finite_violations: v.non_finite,
            run_seed: case.run_seed,
        }
    }

    fn fields(&self) -> [String; 28] {
        let o = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
        [
            self.case.to_string(),
            csv_quote(&self.cell),
            self.seed.to_string(),
            csv_quote(&self.test),
            csv_quote(&self.set),
            self.speed_factor.to_string(),
            self.person_dx_m.to_string(),
            self.person_dy_m.to_string(),
            self.mp_dx_m.to_string(),
            self.mp_dy_m.to_string(),
            self.mp_dz_m.to_string(),
            self.hand_over.to_string(),
            o(self.hand_over_time_s),
            o(self.waiting_time_s),
            o(self.true_hand_over_distance_m),
            o(self.sensed_hand_over_distance_m),
            self.min_true_hand_tool_distance_m.to_string(),
            self.min_true_body_distance_m.to_string(),
            self.max_tcp_speed_m_s.to_string(),
            self.max_stopping_distance_m.to_string(),
            self.violations.to_string(),
            self.hand_too_close.to_string(),
            self.body_too_close.to_string(),
            self.tcp_speed_violations.to_string(),
            self.joint_violations.to_string(),
            csv_quote(&self.no_hand_over_reason),
            self.non_finite_violations.to_string(),
            self.run_seed.to_string(),
        ]
    }

    fn from_fields(f: &[String]) -> Result<Self, String> {
        fn num<T: std::str::FromStr>(f: &[String], i: usize) -> Result<T, String> {
            f[i].parse()
                .map_err(|_| format!("{}: cannot read '{}'", RUNS_CSV_COLUMNS[i], f[i]))
        }
        let opt = |i: usize| -> Result<Option<f64>, String> {
            if f[i].is_empty() {
                Ok(None)
            } else {
                num(f, i).map(Some)
            }
        };
        Ok(Self {
            case: num(f, 0)?,
            cell: f[1].clone(),
            seed: num(f, 2)?,
            test: f[3].clone(),
            set: f[4].clone(),
            speed_factor: num(f, 5)?,
            person_dx_m: num(f, 6)?,
            person_dy_m: num(f, 7)?,
            mp_dx_m: num(f, 8)?,
            mp_dy_m: num(f, 9)?,
            mp_dz_m: num(f, 10)?,
            hand_over: num(f, 11)?,
            hand_over_time_s: opt(12)?,
            waiting_time_s: opt(13)?,
            true_hand_over_distance_m: opt(14)?,
            sensed_hand_over_distance_m: opt(15)?,
            min_true_hand_tool_distance_m: num(f, 16)?,
            min_true_body_distance_m: num(f, 17)?,
            max_tcp_speed_m_s: num(f, 18)?,
            max_stopping_distance_m: num(f, 19)?,
            violations: num(f, 20)?,
            hand_too_close: num(f, 21)?,
            body_too_close: num(f, 22)?,
            tcp_speed_violations: num(f, 23)?,
            joint_violations: num(f, 24)?,
            no_hand_over_reason: f[25].clone(),
            non_finite_violations: num(f, 26)?,
            run_seed: num(f, 27)?,
        })
    }
}

/// A CSV field: quoted (with `"` doubled) if it holds a comma, a quote or a line break.
fn csv_quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// Splits CSV text into records of fields (RFC 4180 quoting).
fn csv_records(text: &str) -> Result<Vec<Vec<String>>, String> {
    let mut records = Vec::new();
    let mut record = Vec::new();
    let mut field = String::new();
    let mut chars = text.chars().peekable();
    let mut quoted = false;
    let mut any = false;
    while let Some(c) = chars.next() {
        any = true;
        if quoted {
            match c {
                '"' if chars.peek() == Some(&'"') => {
                    chars.next();
                    field.push('"');
                }
                '"' => quoted = false,
                _ => field.push(c),
            }
            continue;
        }
        match c {
            '"' if field.is_empty() => quoted = true,
            ',' => record.push(std::mem::take(&mut field)),
            '\r' if chars.peek() == Some(&'\n') => {}
            '\n' => {
                record.push(std::mem::take(&mut field));
                records.push(std::mem::take(&mut record));
                any = false;
            }
            _ => field.push(c),
        }
    }
    if quoted {
        return Err("unterminated quoted field".into());
    }
    if any {
        record.push(field);
        records.push(record);
    }
    Ok(records)
}

/// `runs.csv`: the header ([`RUNS_CSV_COLUMNS`]) and one line per row, in the given order.
pub fn runs_csv(rows: &[CaseRow]) -> String {
    let mut out = RUNS_CSV_COLUMNS.join(",");
    out.push('\n');
    for r in rows {
        out.push_str(&r.fields().join(","));
        out.push('\n');
    }
    out
}

/// Reads a `runs.csv` written by [`runs_csv`] back into rows (exactly: writing them again
/// gives the same text); `origin` names the file in errors.
///
/// # Errors
/// [`SimError::Spec`] naming the file, the line and the column if the header is not
/// [`RUNS_CSV_COLUMNS`] or a value cannot be read.
pub fn parse_runs_csv(text: &str, origin: &str) -> Result<Vec<CaseRow>, SimError> {
    let bad = |reason: String| SimError::Spec {
        origin: origin.to_owned(),
        reason,
    };
    let records = csv_records(text).map_err(bad)?;
    let mut it = records.into_iter();
    let header = it.next().ok_or_else(|| bad("empty file".into()))?;
    if header != RUNS_CSV_COLUMNS {
        return Err(bad(format!(
            "line 1: the header is not that of runs.csv ({})",
            RUNS_CSV_COLUMNS.join(",")
        )));
    }
    it.enumerate()
        .map(|(i, rec)| {
            if rec.len() != RUNS_CSV_COLUMNS.len() {
                return Err(bad(format!(
                    "line {}: {} fields, expected {}",
                    i + 2,
                    rec.len(),
                    RUNS_CSV_COLUMNS.len()
                )));
            }
            CaseRow::from_fields(&rec).map_err(|e| bad(format!("line {}: {e}", i + 2)))
        })
        .collect()
}

/// Violation counts (ticks) summed over runs, by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ViolationCounts {
    /// Every kind.
    pub total: usize,
    /// True hand–tool distance below `R_H − 20 mm`.
    pub hand_too_close: usize,
    /// True robot–body clearance below the minimum.
    pub body_too_close: usize,
    /// Actual TCP speed over the cap (+1 %).
    pub tcp_speed: usize,
    /// Joint position or speed limits.
    pub joint: usize,
    /// Non-finite joint values.
    pub non_finite: usize,
}

/// The summary of one cell's runs (or of all runs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellSummary {
    /// Cell name (`all` for the overall summary).
    pub cell: String,
    /// Number of runs.
    pub runs: usize,
    /// Runs with a hand-over.
    pub hand_overs: usize,
    /// `hand_overs / runs` (0 without runs).
    pub hand_over_rate: f64,
    /// Runs with at least one violation.
    pub runs_with_violations: usize,
    /// Violating ticks summed over the runs, by kind.
    pub violations: ViolationCounts,
    /// Smallest true hand–tool distance over every run (m).
    pub min_true_hand_tool_distance_m: Option<f64>,
    /// Smallest true robot–body clearance over every run (m).
    pub min_true_body_distance_m: Option<f64>,
    /// Range `[min, max]` of the true hand–tool distance at the hand-over (m), over the
    /// runs with a hand-over.
    pub true_hand_over_distance_m: Option<[f64; 2]>,
    /// Mean waiting time over the runs with a hand-over (s).
    pub mean_waiting_time_s: Option<f64>,
    /// Largest TCP speed over every run (m/s).
    pub max_tcp_speed_m_s: Option<f64>,
    /// Largest stopping distance over every run (m).
    pub max_stopping_distance_m: Option<f64>,
}

/// The summary of a campaign's rows: per cell (in order of first appearance, i.e. spec
/// order for a whole campaign) and overall.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignSummary {
    /// Number of rows summarised.
    pub cases: usize,
    /// Per cell.
    pub cells: Vec<CellSummary>,
    /// Every row.
    pub overall: CellSummary,
}

impl CampaignSummary {
    /// Names of the cells with at least one violation.
    pub fn cells_with_violations(&self) -> Vec<&str> {
        self.cells
            .iter()
            .filter(|c| c.violations.total > 0)
            .map(|c| c.cell.as_str())
            .collect()
    }
}

fn cell_summary<'a>(cell: &str, rows: impl Iterator<Item = &'a CaseRow>) -> CellSummary {
    let fmin = |a: Option<f64>, b: f64| Some(a.map_or(b, |a| a.min(b)));
    let fmax = |a: Option<f64>, b: f64| Some(a.map_or(b, |a| a.max(b)));
    let mut s = CellSummary {
        cell: cell.to_owned(),
        runs: 0,
        hand_overs: 0,
        hand_over_rate: 0.0,
        runs_with_violations: 0,
        violations: ViolationCounts::default(),
        min_true_hand_tool_distance_m: None,
        min_true_body_distance_m: None,
        true_hand_over_distance_m: None,
        mean_waiting_time_s: None,
        max_tcp_speed_m_s: None,
        max_stopping_distance_m: None,
    };
    let mut wait_sum = 0.0;
    let mut wait_n = 0usize;
    for r in rows {
        s.runs += 1;
        s.hand_overs += usize::from(r.hand_over);
        s.runs_with_violations += usize::from(r.violations > 0);
        let v = &mut s.violations;
        v.total += r.violations;
        v.hand_too_close += r.hand_too_close;
        v.body_too_close += r.body_too_close;
        v.tcp_speed += r.tcp_speed_violations;
        v.joint += r.joint_violations;
        v.non_finite += r.non_finite_violations;
        s.min_true_hand_tool_distance_m = fmin(
            s.min_true_hand_tool_distance_m,
            r.min_true_hand_tool_distance_m,
        );
        s.min_true_body_distance_m = fmin(s.min_true_body_distance_m, r.min_true_body_distance_m);
        s.max_tcp_speed_m_s = fmax(s.max_tcp_speed_m_s, r.max_tcp_speed_m_s);
        s.max_stopping_distance_m = fmax(s.max_stopping_distance_m, r.max_stopping_distance_m);
        if let Some(d) = r.true_hand_over_distance_m {
            s.true_hand_over_distance_m = Some(match s.true_hand_over_distance_m {
                Some([lo, hi]) => [lo.min(d), hi.max(d)],
                None => [d, d],
            });
        }
        if let Some(w) = r.waiting_time_s {
            wait_sum += w;
            wait_n += 1;
        }
    }
    if s.runs > 0 {
        s.hand_over_rate = s.hand_overs as f64 / s.runs as f64;
    }
    if wait_n > 0 {
        s.mean_waiting_time_s = Some(wait_sum / wait_n as f64);
    }
    s
}

/// Summarises `rows` per cell and overall (sums and extremes in row order, so the same rows
/// give the same summary).
pub fn campaign_summary(rows: &[CaseRow]) -> CampaignSummary {
    let mut names: Vec<&str> = Vec::new();
    for r in rows {
        if !names.contains(&r.cell.as_str()) {
            names.push(&r.cell);
        }
    }
    CampaignSummary {
        cases: rows.len(),
        cells: names
            .iter()
            .map(|n| cell_summary(n, rows.iter().filter(|r| r.cell == *n)))
            .collect(),
        overall: cell_summary("all", rows.iter()),
    }
}

/// The columns of `summary.csv`, in order.
pub const SUMMARY_CSV_COLUMNS: [&str; 18] = [
    "cell",
    "runs",
    "hand_overs",
    "hand_over_rate",
    "runs_with_violations",
    "violations",
    "hand_too_close",
    "body_too_close",
    "tcp_speed_violations",
    "joint_violations",
    "non_finite_violations",
    "min_true_hand_tool_distance_m",
    "min_true_body_distance_m",
    "min_true_hand_over_distance_m",
    "max_true_hand_over_distance_m",
    "mean_waiting_time_s",
    "max_tcp_speed_m_s",
    "max_stopping_distance_m",
];

/// `summary.csv`: the header ([`SUMMARY_CSV_COLUMNS`]) and one line per cell, in the
/// summary's order (the overall line is in `summary.json` only).
pub fn summary_csv(summary: &CampaignSummary) -> String {
    let o = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    let mut out = SUMMARY_CSV_COLUMNS.join(",");
    out.push('\n');
    for c in &summary.cells {
        let v = &c.violations;
        let (lo, hi) = match c.true_hand_over_distance_m {
            Some([lo, hi]) => (Some(lo), Some(hi)),
            None => (None, None),
        };
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            csv_quote(&c.cell),
            c.runs,
            c.hand_overs,
            c.hand_over_rate,
            c.runs_with_violations,
            v.total,
            v.hand_too_close,
            v.body_too_close,
            v.tcp_speed,
            v.joint,
            v.non_finite,
            o(c.min_true_hand_tool_distance_m),
            o(c.min_true_body_distance_m),
            o(lo),
            o(hi),
            o(c.mean_waiting_time_s),
            o(c.max_tcp_speed_m_s),
            o(c.max_stopping_distance_m),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(case: usize, cell: &str, reason: &str) -> CaseRow {
        CaseRow {
            case,
            cell: cell.into(),
            seed: 3,
            test: "mj1".into(),
            set: "minimum_jerk".into(),
            speed_factor: 0.6,
            person_dx_m: -0.012_345_678_9,
            person_dy_m: 0.0,
            mp_dx_m: 1e-17,
            mp_dy_m: -0.2,
            mp_dz_m: 0.1,
            hand_over: reason.is_empty(),
            hand_over_time_s: reason.is_empty().then_some(2.1),
            waiting_time_s: None,
            true_hand_over_distance_m: Some(0.123),
            sensed_hand_over_distance_m: None,
            min_true_hand_tool_distance_m: 0.1,
            min_true_body_distance_m: f64::INFINITY,
            max_tcp_speed_m_s: 0.25,
            max_stopping_distance_m: 0.0,
            violations: 2,
            hand_too_close: 1,
            body_too_close: 1,
            tcp_speed_violations: 0,
            joint_violations: 0,
            no_hand_over_reason: reason.into(),
            non_finite_violations: 0,
            run_seed: u64::MAX,
        }
    }

    #[test]
    fn runs_csv_reads_back_exactly() {
        let rows = vec![
            row(0, "none", ""),
            row(
                1,
                "a,\"b\"",
                "final distance 0.3 m, never \"close\"\nsecond line",
            ),
        ];
        let text = runs_csv(&rows);
        let back = parse_runs_csv(&text, "x.csv").unwrap();
        assert_eq!(back, rows);
        assert_eq!(runs_csv(&back), text);
        assert_eq!(text.lines().next().unwrap(), RUNS_CSV_COLUMNS.join(","));
    }

    #[test]
    fn a_foreign_csv_is_refused() {
        let e = parse_runs_csv("a,b\n1,2\n", "x.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.csv") && e.contains("header"), "{e}");
        let mut text = runs_csv(&[row(0, "none", "")]);
        text = text.replace(",true,", ",maybe,");
        let e = parse_runs_csv(&text, "x.csv").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("hand_over"), "{e}");
    }

    #[test]
    fn summary_counts_per_cell() {
        let rows = vec![row(0, "a", ""), row(1, "a", "no"), row(2, "b", "")];
        let s = campaign_summary(&rows);
        assert_eq!(s.cells.len(), 2);
        assert_eq!(s.cells[0].runs, 2);
        assert_eq!(s.cells[0].hand_overs, 1);
        assert_eq!(s.cells[0].hand_over_rate, 0.5);
        assert_eq!(s.overall.violations.total, 6);
        assert_eq!(s.cells_with_violations(), ["a", "b"]);
        assert_eq!(summary_csv(&s).lines().count(), 3);
    }

    #[test]
    fn uniform_draws_stay_in_range_and_zero_is_exact() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..1000 {
            let x = uniform(&mut rng, 0.2);
            assert!((-0.2..0.2).contains(&x));
            let z = uniform(&mut rng, 0.0);
            assert!(z == 0.0 && z.is_sign_positive());
        }
    }
}
