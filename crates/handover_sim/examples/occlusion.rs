//! How often each virtual sensor sees the receiving hand as tracked, inferred or not at all
//! during the last second before the hand-over, per run of the default experiment: the
//! numbers behind the choice of sensor poses.
//!
//! `cargo run --release -p handover_sim --example occlusion`

use handover_core::Side;
use handover_core::TrackingState;
use handover_sim::{Scenario, prepare};

fn main() {
    let mut scenario = Scenario::paper_protocol();
    // Optional: try other poses, `SENSORS="ax,ay,az;bx,by,bz;lx,ly,lz"` (positions of A and B,
    // the point both look at), or `SENSORS=narrow` for the earlier default layout.
    if std::env::var("SENSORS").as_deref() == Ok("narrow") {
        scenario.sensors = handover_perception::SensorLayout::narrow();
    } else if let Ok(spec) = std::env::var("SENSORS") {
        let p: Vec<[f64; 3]> = spec
            .split(';')
            .map(|t| {
                let v: Vec<f64> = t
                    .split(',')
                    .map(|x| x.trim().parse().expect("number"))
                    .collect();
                [v[0], v[1], v[2]]
            })
            .collect();
        scenario.sensors.sensor_a.position_m = p[0];
        scenario.sensors.sensor_b.position_m = p[1];
        scenario.sensors.sensor_a.look_at_m = p[2];
        scenario.sensors.sensor_b.look_at_m = p[2];
    }
    let prep = prepare(scenario, None).expect("scenario");
    let runs = prep.run_all(&|| {}).expect("runs");
    let mut totals = [[0usize; 3]; 2];
    for r in &runs {
        let Some(t_ho) = r.metrics.hand_over_time_s else {
            continue;
        };
        let side = if r.meeting_point <= 2 {
            Side::Right
        } else {
            Side::Left
        };
        let mut counts = [[0usize; 3]; 2];
        for (t, views) in r.ticks.iter().zip(&r.sensor_views) {
            if t.t_s < t_ho - 1.0 || t.t_s > t_ho {
                continue;
            }
            for (s, v) in views.iter().enumerate() {
                let state = v.map(|v| {
                    let h = v.state(side.hand());
                    if h.is_usable() {
                        h
                    } else {
                        v.state(side.wrist())
                    }
                });
                let k = match state {
                    Some(TrackingState::Tracked) => 0,
                    Some(TrackingState::Inferred) => 1,
                    _ => 2,
                };
                counts[s][k] += 1;
                totals[s][k] += 1;
            }
        }
        println!(
            "{:<12} sensor_a tracked/inferred/none {:?}  sensor_b {:?}",
            r.name, counts[0], counts[1]
        );
    }
    println!(
        "all runs: sensor_a {:?}, sensor_b {:?}",
        totals[0], totals[1]
    );
    let d: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.metrics.hand_over_distance_m)
        .collect();
    let lo = d.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = d.iter().copied().fold(0.0, f64::max);
    println!(
        "hand-overs {} of {}, true distance {lo:.3}–{hi:.3} m",
        d.len(),
        runs.len()
    );
}
