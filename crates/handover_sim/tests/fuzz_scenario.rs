//! Seeded mutational fuzzing of the scenario and campaign-spec readers (issue #13) over the
//! repository's scenario and sweep files and the embedded default as seeds
//! (`handover_core::fuzz`). Parsing and validation only (no run). No mutant may panic, take
//! more than 10 s, or allocate more than 256 MiB.

use std::path::Path;
use std::time::Duration;

use handover_core::fuzz::{FuzzLimits, MemoryLimit, fuzz};
use handover_sim::{CampaignSpec, Scenario};

#[global_allocator]
static ALLOC: cap::Cap<std::alloc::System> = cap::Cap::new(std::alloc::System, usize::MAX);

fn files(dir: &str) -> Vec<(String, Vec<u8>)> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(dir);
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn scenario_and_spec_readers_survive_mutants() {
    let lim = FuzzLimits {
        deadline: Duration::from_secs(10),
        memory: Some(MemoryLimit {
            allocated: || ALLOC.allocated(),
            set_limit: |n| {
                let _ = ALLOC.set_limit(n);
            },
            max_parse_bytes: 256 << 20,
        }),
    };
    let mut seeds = files("configs/scenarios");
    seeds.push((
        "embedded default".to_owned(),
        Scenario::paper_protocol()
            .to_toml_string()
            .unwrap()
            .into_bytes(),
    ));
    let r = fuzz("scenario_toml", &seeds, 1000, 31, lim, |b| {
        Scenario::from_toml_str(&String::from_utf8_lossy(b), "m.toml")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    eprintln!("scenario_toml: {r:?}");
    let specs = files("configs/sweeps");
    let q = fuzz("campaign_spec_toml", &specs, 400, 32, lim, |b| {
        CampaignSpec::from_toml_str(&String::from_utf8_lossy(b), "m.toml")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    eprintln!("campaign_spec_toml: {q:?}");
    assert_eq!(r.mutants + q.mutants, 1400);
}
