//! Prints, per tick of one predictive run of the default experiment, the sensed hand and
//! the reach prediction (a development aid for the predictor):
//! `cargo run --release -p handover_sim --example predict_trace -- test1_predictive 1.0`.

use handover_sim::{Pipeline, RunPlan, Scenario, SimClock, prepare};
use rand::SeedableRng;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("test1_predictive", String::as_str);
    let factor: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let prep = prepare(Scenario::default_experiment(), None).expect("prepares");
    let s = &prep.scenario;
    let test = s.tests.iter().position(|t| t.name == name).expect("test");
    let fi = s
        .speed_factors
        .iter()
        .position(|f| *f == factor)
        .expect("factor");
    let plan = RunPlan { test, factor: fi };
    let motion = prep.motion(plan).unwrap();
    let v = prep.default_variant(plan);
    let mut pipe = Pipeline::new(
        &prep.model,
        prep.params_for(test),
        &s.workspace,
        &s.fusion,
        &prep.servo,
        v.rig,
        motion.arm,
        s.rate_hz,
        rand_chacha::ChaCha8Rng::seed_from_u64(v.seed),
        v.faults,
        0,
    )
    .unwrap();
    let onset = motion.hand_stop_time_s - motion.reach_duration_s;
    println!(
        "onset {onset:.2} s, stop {:.2} s, T {:.2} s",
        motion.hand_stop_time_s, motion.reach_duration_s
    );
    for k in 0..((motion.hand_stop_time_s + 1.0) * s.rate_hz) as u64 {
        let clock = SimClock {
            tick: k,
            rate_hz: s.rate_hz,
        };
        let (rec, _) = pipe.tick(k, &clock, &motion.truth_at(k, s.rate_hz));
        let h = rec
            .hand_in_world
            .map(|p| format!("{:.3},{:.3},{:.3}", p.x, p.y, p.z))
            .unwrap_or_default();
        let p = pipe.controller_output().prediction.map(|p| {
            format!(
                "t0 {:.2} D {:.2} prog {:.2} end {:.3},{:.3},{:.3} sph {:?} conf {:.2} rms {:.3}",
                p.onset_s,
                p.duration_s,
                p.progress,
                p.endpoint_m.x,
                p.endpoint_m.y,
                p.endpoint_m.z,
                p.meeting_sphere,
                p.confidence,
                p.rms_residual_m
            )
        });
        println!(
            "{:.2} hand {h} true {:.3},{:.3},{:.3} {:?} {}",
            rec.t_s,
            rec.hand_true_in_world.x,
            rec.hand_true_in_world.y,
            rec.hand_true_in_world.z,
            rec.status,
            p.unwrap_or_default()
        );
    }
}
