//! The glue between the live loop's observer hook ([`handover_live::LiveObserver`]) and the
//! Foxglove live view ([`handover_viz::LiveViz`]): each snapshot the loop hands to its
//! observer thread becomes one [`handover_viz::VizTick`] on the WebSocket server and in
//! `live.mcap`. It runs on the observer's own thread, never on the loop's hot path (the
//! loop drops a snapshot rather than wait for it).

use handover_core::{FusionStatus, Skeleton, Workspace};
use handover_live::{LiveObserver, TickSnapshot};
use handover_viz::{LiveViz, VizTick};

/// Publishes every tick the loop shares to a [`LiveViz`] (WebSocket and/or MCAP).
pub(crate) struct FoxgloveObserver {
    viz: LiveViz,
}

impl FoxgloveObserver {
    /// Wraps a started view.
    pub(crate) fn new(viz: LiveViz) -> Self {
        Self { viz }
    }
}

/// The name the live view shows for a fusion status (`both`, `only_a`, `only_b`, `stale`).
fn fusion_name(status: FusionStatus) -> &'static str {
    match status {
        FusionStatus::Both => "both",
        FusionStatus::OnlyA => "only_a",
        FusionStatus::OnlyB => "only_b",
        FusionStatus::Stale => "stale",
    }
}

impl LiveObserver for FoxgloveObserver {
    fn on_start(&mut self, workspace: &Workspace) {
        self.viz.publish_workspace(workspace);
    }

    fn on_tick(&mut self, snap: &TickSnapshot) {
        let sensors: Vec<(&str, &Skeleton)> = snap
            .sensor_names
            .iter()
            .zip(snap.sensors.iter())
            .filter_map(|(name, skeleton)| skeleton.as_ref().map(|s| (name.as_str(), s)))
            .collect();
        let tick = VizTick {
            stamp_s: snap.stamp_s,
            link_origins_m: &snap.link_origins_m,
            tool_m: snap.tool_m,
            fused: (snap.fusion_status != FusionStatus::Stale).then_some(&snap.fused),
            sensors: &sensors,
            target_m: snap.target_m,
            status: snap.status.name(),
            phase: snap.phase.name(),
            latency_us: snap.receive_to_command_us.unwrap_or(f64::NAN),
            q_rad: &snap.q_rad,
            fusion: fusion_name(snap.fusion_status),
            ..Default::default()
        };
        self.viz.publish_tick(&tick);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_fusion_status_has_the_name_the_view_documents() {
        let names: Vec<_> = [
            FusionStatus::Both,
            FusionStatus::OnlyA,
            FusionStatus::OnlyB,
            FusionStatus::Stale,
        ]
        .into_iter()
        .map(fusion_name)
        .collect();
        assert_eq!(names, ["both", "only_a", "only_b", "stale"]);
        // The same spelling as the serde (JSON) name of the status.
        for s in [FusionStatus::OnlyA, FusionStatus::Stale] {
            let json = serde_json::to_string(&s).unwrap();
            assert_eq!(json.trim_matches('"'), fusion_name(s));
        }
    }
}
