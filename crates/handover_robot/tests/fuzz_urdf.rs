//! Seeded mutational fuzzing of the URDF reader (issue #13) over the repository's URDFs as
//! seeds (`handover_core::fuzz`); an accepted arm then goes through forward kinematics at
//! q = 0, which must be finite. No mutant may panic, take more than 10 s, or allocate more
//! than 256 MiB.

use std::path::Path;
use std::time::Duration;

use handover_core::fuzz::{FuzzLimits, MemoryLimit, fuzz};
use handover_robot::{UrdfOptions, forward_kinematics, load_urdf_str};

#[global_allocator]
static ALLOC: cap::Cap<std::alloc::System> = cap::Cap::new(std::alloc::System, usize::MAX);

#[test]
fn urdf_reader_survives_mutants() {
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
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let seeds: Vec<(String, Vec<u8>)> = [
        "../../data/robots/iiwa14_drake.urdf",
        "../../data/robots/lbr_iiwa_14_r820_rosi.urdf",
        "tests/fixtures/branchy_arm.urdf",
    ]
    .iter()
    .map(|p| {
        (
            p.rsplit('/').next().unwrap().to_owned(),
            std::fs::read(root.join(p)).unwrap(),
        )
    })
    .collect();
    let r = fuzz("urdf", &seeds, 1200, 21, lim, |b| {
        let text = String::from_utf8_lossy(b);
        let arm = load_urdf_str(&text, &UrdfOptions::default()).map_err(|e| e.to_string())?;
        let model = arm.model;
        let mut data = model.new_data();
        forward_kinematics(&model, &mut data, &vec![0.0; model.dof()]);
        let p = data.base_from_tip.translation.vector;
        assert!(p.iter().all(|v| v.is_finite()), "FK not finite: {p:?}");
        Ok(())
    });
    eprintln!("urdf: {r:?}");
    assert_eq!(r.mutants, 1200);
}

/// The memory bound holds: a "reader" that allocates 1 GiB aborts its test binary (run as a
/// child process so that this test can see the abort).
#[test]
fn a_parse_over_the_memory_limit_aborts() {
    if std::env::var_os("HANDOVER_FUZZ_MEMORY_SELFTEST").is_some() {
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
        let seeds = vec![("s".to_owned(), b"x".to_vec())];
        fuzz("greedy", &seeds, 1, 1, lim, |_| {
            let v = vec![1u8; 1 << 30];
            Err(format!("{}", v[12345]))
        });
        return;
    }
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "a_parse_over_the_memory_limit_aborts",
            "--nocapture",
        ])
        .env("HANDOVER_FUZZ_MEMORY_SELFTEST", "1")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("memory allocation of 1073741824 bytes failed"),
        "{stderr}"
    );
}
