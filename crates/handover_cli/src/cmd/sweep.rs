//! `handover sweep --spec FILE.toml [--out DIR] [--shard i/n] [--threads N] [--dry-run]`: a
//! reproducible fault campaign (`handover_sim::campaign`: cells × seeds × tests × speeds),
//! and `handover sweep merge --out DIR SHARD_DIR...`.
//!
//! Writes into `DIR` (default `handover-sweep/`):
//! - `runs.csv`: one row per case, in case order (`handover_sim::RUNS_CSV_COLUMNS`); no
//!   wall-clock column, so the same spec gives the same bytes on any thread count, sharded
//!   and merged or not;
//! - `summary.json`: `cases_total` (the whole campaign), `shard` (`[i, n]` or null), `cases`
//!   (rows in this output), `cells` and `overall` (`handover_sim::CampaignSummary`), and
//!   `timing_wall_clock` (elapsed time and threads: the only non-deterministic key);
//! - `summary.csv`: one row per cell (`handover_sim::SUMMARY_CSV_COLUMNS`);
//! - `spec.toml`: the spec as parsed (merge checks that every shard ran the same one).
//!
//! Exit status: 0 when the campaign ran (runs without a hand-over included), 1 on an error
//! or when a run has a truth-based safety violation (after writing the outputs; the message
//! names the cells), 2 on a usage error.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use handover_sim::{Campaign, CampaignSpec, CampaignSummary, CaseRow};

/// Arguments of `handover sweep`.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub(crate) struct Args {
    #[command(subcommand)]
    action: Option<Action>,
    /// Campaign spec (TOML), e.g. `configs/sweeps/faults.toml`.
    #[arg(long, required = true)]
    spec: Option<PathBuf>,
    /// Output folder, written atomically (a temporary folder beside it, renamed at the end).
    #[arg(long, default_value = "handover-sweep")]
    out: PathBuf,
    /// Replace a non-empty --out whole (default: refuse it, exit 1).
    #[arg(long)]
    force: bool,
    /// Run only shard `i` of `n` (1-based): the cases whose index k has k mod n = i − 1,
    /// e.g. `--shard $SLURM_ARRAY_TASK_ID/8`. Merge the shards with `handover sweep merge`.
    #[arg(long, value_parser = parse_shard)]
    shard: Option<Shard>,
    /// Number of worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Print the number of cases (and of the shard's) and exit without running.
    #[arg(long)]
    dry_run: bool,
}

#[derive(Debug, clap::Subcommand)]
enum Action {
    /// Merge the outputs of `handover sweep --shard i/n` into one (the same files the
    /// unsharded sweep writes).
    Merge(MergeArgs),
}

/// Arguments of `handover sweep merge`.
#[derive(Debug, clap::Args)]
struct MergeArgs {
    /// Output folder of the merged campaign, written atomically.
    #[arg(long)]
    out: PathBuf,
    /// Replace a non-empty --out whole (default: refuse it, exit 1).
    #[arg(long)]
    force: bool,
    /// The shards' output folders (each with `runs.csv`, `summary.json`, `spec.toml`).
    #[arg(required = true)]
    shards: Vec<PathBuf>,
}

/// `i/n`, 1 ≤ i ≤ n.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Shard {
    i: usize,
    n: usize,
}

fn parse_shard(s: &str) -> Result<Shard, String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("'{s}' is not i/n (e.g. 3/8)"))?;
    let i: usize = i
        .trim()
        .parse()
        .map_err(|_| format!("'{i}' is not a shard number"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("'{n}' is not a shard count"))?;
    if n == 0 || i == 0 || i > n {
        return Err(format!("needs 1 ≤ i ≤ n, got {i}/{n}"));
    }
    Ok(Shard { i, n })
}

pub(crate) fn run(args: Args) -> anyhow::Result<()> {
    if let Some(Action::Merge(m)) = args.action {
        return merge(&m);
    }
    let Some(spec_path) = args.spec else {
        bail!("--spec is required");
    };
    let text = std::fs::read_to_string(&spec_path)
        .with_context(|| format!("cannot read campaign spec {}", spec_path.display()))?;
    let spec = CampaignSpec::from_toml_str(&text, &spec_path.display().to_string())?;
    let base_dir = spec_path.parent().map(Path::to_path_buf);
    let shard = args.shard.map(|s| (s.i, s.n));
    if args.dry_run {
        let n = spec.count_cases(base_dir.as_deref())?;
        match shard {
            Some((i, k)) => println!(
                "{n} cases; shard {i}/{k}: {} cases",
                n.saturating_sub(i - 1).div_ceil(k)
            ),
            None => println!("{n} cases"),
        }
        return Ok(());
    }
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .context("cannot set the thread count")?;
    }
    // The spec, its scenario and every file that names (URDF, recordings): `--force` must
    // not delete any of them.
    let named: Vec<(String, PathBuf)> = spec
        .input_paths(base_dir.as_deref())
        .into_iter()
        .map(|(k, p)| (format!("`{k}` of --spec"), p))
        .collect();
    let mut inputs: Vec<(&str, &Path)> = vec![("--spec", spec_path.as_path())];
    inputs.extend(named.iter().map(|(k, p)| (k.as_str(), p.as_path())));
    handover_results::check_output_not_input(&args.out, &inputs)?;
    let out = handover_results::AtomicDir::create(&args.out, args.force)?;
    let started = Instant::now();
    let campaign = Campaign::new(spec, base_dir.as_deref())?;
    let todo = campaign.shard_cases(shard)?.len();
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(todo as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} {msg} [{bar:30}] {pos}/{len} cases ({elapsed}, eta {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_message("sweeping");
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let rows = campaign.run(shard, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let elapsed_s = started.elapsed().as_secs_f64();
    let timing = serde_json::json!({
        "elapsed_s": elapsed_s,
        "threads": rayon::current_num_threads(),
        "cases_per_s": rows.len() as f64 / elapsed_s.max(1e-9),
    });
    let summary = write_outputs(
        out.path(),
        &rows,
        campaign.cases(),
        shard,
        &campaign.spec().to_toml_string()?,
        timing,
    )?;
    out.commit()?;
    let s = &campaign.prepared().scenario;
    println!(
        "handover sweep: scenario '{}', {} cases ({} cells × {} seeds × {} tests × {} speeds){}, {:.1} s",
        s.name,
        campaign.cases(),
        campaign.spec().cells.len(),
        campaign.spec().seeds.count,
        s.tests.len(),
        s.speed_factors.len(),
        shard
            .map(|(i, n)| format!(", shard {i}/{n}: {} cases", rows.len()))
            .unwrap_or_default(),
        elapsed_s
    );
    finish(&args.out, &summary)
}

/// Writes `runs.csv`, `summary.json`, `summary.csv` and `spec.toml`; returns the summary.
fn write_outputs(
    out: &Path,
    rows: &[CaseRow],
    cases_total: usize,
    shard: Option<(usize, usize)>,
    spec_toml: &str,
    timing: serde_json::Value,
) -> anyhow::Result<CampaignSummary> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let summary = handover_sim::campaign_summary(rows);
    let mut json = serde_json::Map::new();
    json.insert("cases_total".into(), cases_total.into());
    json.insert(
        "shard".into(),
        shard.map_or(serde_json::Value::Null, |(i, n)| serde_json::json!([i, n])),
    );
    if let serde_json::Value::Object(m) = serde_json::to_value(&summary)? {
        json.extend(m);
    }
    json.insert("timing_wall_clock".into(), timing);
    let write = |name: &str, text: String| {
        let p = out.join(name);
        std::fs::write(&p, text).with_context(|| format!("cannot write {}", p.display()))
    };
    write("runs.csv", handover_sim::runs_csv(rows))?;
    write(
        "summary.json",
        serde_json::to_string_pretty(&serde_json::Value::Object(json))? + "\n",
    )?;
    write("summary.csv", handover_sim::summary_csv(&summary))?;
    write("spec.toml", spec_toml.to_owned())?;
    Ok(summary)
}

/// Prints the per-cell table; fails (exit 1) when any run violated a safety invariant.
fn finish(out: &Path, summary: &CampaignSummary) -> anyhow::Result<()> {
    let mm = |v: Option<f64>| {
        v.map(|x| format!("{:.0}", x * 1e3))
            .unwrap_or_else(|| "-".into())
    };
    println!(
        "  {:<20} {:>7} {:>9} {:>7} {:>10} {:>13} {:>13}",
        "cell", "runs", "handovers", "rate", "violations", "min hand [mm]", "min body [mm]"
    );
    for c in summary
        .cells
        .iter()
        .chain(std::iter::once(&summary.overall))
    {
        println!(
            "  {:<20} {:>7} {:>9} {:>6.1}% {:>10} {:>13} {:>13}",
            c.cell,
            c.runs,
            c.hand_overs,
            100.0 * c.hand_over_rate,
            c.violations.total,
            mm(c.min_true_hand_tool_distance_m),
            mm(c.min_true_body_distance_m)
        );
    }
    println!("  results in {}", out.display());
    let bad = summary.cells_with_violations();
    if !bad.is_empty() {
        bail!(
            "truth-based safety violations in {} runs ({} ticks: {:?}), cells: {} (see {})",
            summary.overall.runs_with_violations,
            summary.overall.violations.total,
            summary.overall.violations,
            bad.join(", "),
            out.join("runs.csv").display()
        );
    }
    Ok(())
}

/// What a shard's `summary.json` says: the campaign's case count and the shard's elapsed
/// wall-clock time.
fn shard_info(dir: &Path) -> anyhow::Result<(usize, Option<f64>)> {
    let p = dir.join("summary.json");
    let text =
        std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("cannot parse {}", p.display()))?;
    let total = v["cases_total"]
        .as_u64()
        .with_context(|| format!("{}: no cases_total (not a sweep output?)", p.display()))?;
    Ok((total as usize, v["timing_wall_clock"]["elapsed_s"].as_f64()))
}

fn merge(args: &MergeArgs) -> anyhow::Result<()> {
    let inputs: Vec<(&str, &Path)> = args
        .shards
        .iter()
        .map(|s| ("shard folder", s.as_path()))
        .collect();
    handover_results::check_output_not_input(&args.out, &inputs)?;
    let out = handover_results::AtomicDir::create(&args.out, args.force)?;
    let mut rows: Vec<CaseRow> = Vec::new();
    let mut spec: Option<(String, &PathBuf)> = None;
    let mut total: Option<usize> = None;
    let mut elapsed = 0.0;
    for dir in &args.shards {
        let spec_path = dir.join("spec.toml");
        let text = std::fs::read_to_string(&spec_path)
            .with_context(|| format!("cannot read {}", spec_path.display()))?;
        match &spec {
            None => spec = Some((text, dir)),
            Some((first, first_dir)) if *first != text => bail!(
                "{} and {} ran different campaign specs (spec.toml differs)",
                first_dir.display(),
                dir.display()
            ),
            Some(_) => {}
        }
        let (n, t) = shard_info(dir)?;
        match total {
            None => total = Some(n),
            Some(m) if m != n => bail!(
                "{} has cases_total {n}, the other shards {m}",
                dir.display()
            ),
            Some(_) => {}
        }
        elapsed += t.unwrap_or(0.0);
        let p = dir.join("runs.csv");
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
        rows.extend(handover_sim::parse_runs_csv(
            &text,
            &p.display().to_string(),
        )?);
    }
    let (Some((spec_toml, _)), Some(total)) = (spec, total) else {
        bail!("no shard folders given");
    };
    rows.sort_by_key(|r| r.case);
    for w in rows.windows(2) {
        if w[0].case == w[1].case {
            bail!(
                "case {} appears in more than one shard (a shard given twice?)",
                w[0].case
            );
        }
    }
    if rows.len() != total || rows.last().is_some_and(|r| r.case >= total) {
        let have: std::collections::BTreeSet<usize> = rows.iter().map(|r| r.case).collect();
        let missing: Vec<String> = (0..total)
            .filter(|k| !have.contains(k))
            .take(10)
            .map(|k| k.to_string())
            .collect();
        bail!(
            "the shards hold {} of the campaign's {total} cases; missing cases include {} (is a shard missing?)",
            rows.len(),
            missing.join(", ")
        );
    }
    let timing = serde_json::json!({
        "merged_shards": args.shards.len(),
        "elapsed_s_sum": elapsed,
    });
    let summary = write_outputs(out.path(), &rows, total, None, &spec_toml, timing)?;
    out.commit()?;
    println!(
        "handover sweep merge: {} shards, {} cases",
        args.shards.len(),
        rows.len()
    );
    finish(&args.out, &summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse() {
        assert_eq!(parse_shard("3/8"), Ok(Shard { i: 3, n: 8 }));
        assert_eq!(parse_shard("1/1"), Ok(Shard { i: 1, n: 1 }));
        for bad in ["0/3", "4/3", "1/0", "3", "a/b", "-1/3"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
    }
}
