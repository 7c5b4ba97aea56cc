//! `handover run [--scenario FILE] [--out DIR] [--seed N]`: the paper's experiment.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::Context;

/// Arguments of `handover run`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// Scenario file (TOML). Default: the embedded paper protocol
    /// (`handover config print-default`).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Output folder, written atomically (a temporary folder beside it, renamed at the end).
    #[arg(long, default_value = "handover-out")]
    out: PathBuf,
    /// Replace a non-empty --out whole (default: refuse it, exit 1).
    #[arg(long)]
    force: bool,
    /// Override the scenario's seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Run with ideal sensing (the true skeleton, no sensors, no fusion).
    #[arg(long)]
    ideal_sensing: bool,
    /// Skip figures, the HTML report and the MCAP replay (metrics and ticks only).
    #[arg(long)]
    no_report: bool,
    /// Number of worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
}

pub(crate) fn run(args: Args) -> anyhow::Result<()> {
    let (mut scenario, base_dir, origin) = match &args.scenario {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read scenario {}", path.display()))?;
            (
                handover_sim::Scenario::from_toml_str(&text, &path.display().to_string())?,
                path.parent().map(|p| p.to_path_buf()),
                path.display().to_string(),
            )
        }
        None => (
            handover_sim::Scenario::default_experiment(),
            None,
            "embedded default".to_owned(),
        ),
    };
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    if args.ideal_sensing {
        scenario.sensing = handover_sim::Sensing::Ideal;
    }
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .context("cannot set the thread count")?;
    }
    if let Some(path) = &args.scenario {
        // The scenario and every file it names (URDF, recordings): `--force` must not delete
        // any of them.
        let named: Vec<(String, std::path::PathBuf)> = scenario
            .input_paths(base_dir.as_deref())
            .into_iter()
            .map(|(k, p)| (format!("`{k}` of --scenario"), p))
            .collect();
        let mut inputs: Vec<(&str, &std::path::Path)> = vec![("--scenario", path.as_path())];
        inputs.extend(named.iter().map(|(k, p)| (k.as_str(), p.as_path())));
        handover_results::check_output_not_input(&args.out, &inputs)?;
    }
    // The same validation and preparation `handover config check` does.
    let prep = handover_sim::prepare_from(scenario, &origin, base_dir.as_deref())?;
    // Refuse a non-empty --out before any work; everything goes into `out.path()` until the
    // commit, so a failure leaves the destination as it was.
    let out = handover_results::AtomicDir::create(&args.out, args.force)?;
    let n_runs = prep.plan().len();
    tracing::info!(
        "scenario '{}' ({origin}): {n_runs} runs, seed {}, writing into {}",
        prep.scenario.name,
        prep.scenario.seed,
        args.out.display()
    );
    tracing::debug!("worker threads: {}", rayon::current_num_threads());
    let started = std::time::Instant::now();
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(n_runs as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} {msg} [{bar:30}] {pos}/{len} runs ({elapsed})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_message("simulating");
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let summary = prep.run_summary(&|| bar.inc(1))?;
    bar.finish_and_clear();
    tracing::info!(
        "{n_runs} runs simulated in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    handover_results::write_outputs(
        out.path(),
        &summary,
        &prep.scenario.to_toml_string()?,
        prep.model.dof(),
    )?;
    if !args.no_report {
        crate::cmd::report::write_report(out.path(), &prep, &summary)?;
    }
    out.commit()?;
    tracing::info!(
        "wrote {} in {:.1} s",
        args.out.display(),
        started.elapsed().as_secs_f64()
    );
    print_summary(&args.out, &prep, &summary);
    if summary.violations.total() > 0 {
        anyhow::bail!(
            "safety invariants were violated in {} ticks: {:?}",
            summary.violations.total(),
            summary.violations
        );
    }
    Ok(())
}

fn print_summary(
    out: &std::path::Path,
    prep: &handover_sim::PreparedExperiment,
    summary: &handover_results::Summary,
) {
    let s = &prep.scenario;
    println!(
        "handover run: scenario '{}', seed {}, {} runs ({} tests × {} speeds), sensing {}",
        s.name,
        s.seed,
        summary.runs.len(),
        s.tests.len(),
        s.speed_factors.len(),
        s.sensing.name()
    );
    for c in &summary.calibration {
        println!(
            "  calibration {}: translation error {:.1} mm, rotation error {:.2}°",
            c.sensor,
            c.translation_error_m * 1e3,
            c.rotation_error_deg
        );
    }
    println!(
        "  {:<14} {:>6} {:>7} {:>9} {:>9} {:>8} {:>9}",
        "run", "T [s]", "stop[s]", "handover", "wait [T]", "d_ho [m]", "path [m]"
    );
    for r in &summary.runs {
        let m = &r.metrics;
        let f = |v: Option<f64>, p: usize| {
            v.map(|x| format!("{x:.p$}"))
                .unwrap_or_else(|| "none".into())
        };
        println!(
            "  {:<14} {:>6.2} {:>7.2} {:>9} {:>9} {:>8} {:>9.3}",
            r.name,
            m.reach_duration_s,
            m.hand_stop_time_s,
            f(m.hand_over_time_s, 2),
            f(m.waiting_time_t, 2),
            f(m.hand_over_distance_m, 3),
            m.tool_path_length_m
        );
        if !m.no_hand_over_reason.is_empty() {
            println!("      no hand-over: {}", m.no_hand_over_reason);
        }
    }
    for (set, fs) in &summary.findings {
        let warnings = handover_results::distinct_warnings(summary.runs_of_set(set));
        if !warnings.is_empty() {
            println!("  warnings ({set}, {}):", warnings.len());
            for w in &warnings {
                println!("    - {w}");
            }
        }
        println!("  findings ({set}):");
        for f in fs {
            println!("    {} [{}] {}", f.id, f.verdict, f.claim);
            println!("        paper: {}", f.paper);
            println!("        ours:  {}", f.ours);
        }
    }
    let c = &summary.compute_time_us;
    println!(
        "  compute per tick (median / p99 / max µs): sensors {:.1}/{:.1}/{:.1}, fusion {:.1}/{:.1}/{:.1}, control {:.1}/{:.1}/{:.1}",
        c.sensors.median_us,
        c.sensors.p99_us,
        c.sensors.max_us,
        c.fusion.median_us,
        c.fusion.p99_us,
        c.fusion.max_us,
        c.control.median_us,
        c.control.p99_us,
        c.control.max_us
    );
    println!(
        "  safety checks over every tick: {} violations; results in {}",
        summary.violations.total(),
        out.display()
    );
}
