//! `handover kinematics`: forward kinematics and tip Jacobian of an arm, one JSON object per
//! configuration per line, with the field names and meaning of `data/anchors/*.json`:
//!
//! ```text
//! {"tip_position_m":[x,y,z],"tip_rotation_rowmajor":[9 numbers],
//!  "jacobian_rows_linear_then_angular":[[n numbers] x 6]}
//! ```
//! Pose of the tip frame in the base frame (m); Jacobian 6 × n, origin at the tip, base
//! axes, rows vx vy vz wx wy wz.
//!
//! Configurations come from `--q "q1,...,qn"` or from `--q-file FILE` (one per line,
//! comma- or space-separated, rad or m; blank lines and `#` comments skipped). All input is
//! checked before anything is printed, so a bad line yields no partial output.

use anyhow::{Context, bail};
use handover_robot::{ArmModel, UrdfOptions, forward_kinematics, jacobian_at_tip, load_urdf_file};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `handover kinematics`.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// `iiwa14` (the built-in LBR iiwa 14 R820, tip = flange `iiwa_link_ee_kuka`) or the path
    /// of a URDF file.
    #[arg(long, value_name = "iiwa14|PATH.urdf")]
    robot: String,
    /// Tip frame (a URDF link). Default for a URDF: the deepest leaf below the base (an
    /// error if two leaves tie, e.g. Drake's iiwa file: pass `--tip iiwa_link_ee_kuka`).
    #[arg(long, value_name = "FRAME")]
    tip: Option<String>,
    /// Base frame (a URDF link). Default: the URDF's root.
    #[arg(long, value_name = "FRAME")]
    base: Option<String>,
    /// One configuration, comma- or space-separated (rad for revolute, m for prismatic).
    #[arg(
        long,
        value_name = "q1,...,qn",
        allow_hyphen_values = true,
        conflicts_with = "q_file",
        required_unless_present = "q_file"
    )]
    q: Option<String>,
    /// A file of configurations, one per line (comma- or space-separated; blank lines and
    /// `#` comments skipped).
    #[arg(long, value_name = "FILE")]
    q_file: Option<PathBuf>,
}

/// One output line.
#[derive(Debug, serde::Serialize)]
struct KinematicsLine {
    tip_position_m: [f64; 3],
    tip_rotation_rowmajor: [f64; 9],
    jacobian_rows_linear_then_angular: Vec<Vec<f64>>,
}

pub(crate) fn run(args: Args) -> anyhow::Result<()> {
    let model = load_model(&args)?;
    let n = model.dof();
    let configurations: Vec<Vec<f64>> = match (&args.q, &args.q_file) {
        (Some(q), _) => {
            let values = parse_values(q).map_err(|e| anyhow::anyhow!("--q: {e}"))?;
            check_count(&values, n).map_err(|e| anyhow::anyhow!("--q: {e}"))?;
            vec![values]
        }
        (None, Some(path)) => read_q_file(path, n)?,
        (None, None) => bail!("give --q or --q-file"),
    };

    tracing::info!(
        "kinematics of {}: {n} joints, {} configurations",
        args.robot,
        configurations.len()
    );
    let mut data = model.new_data();
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    for (k, q) in configurations.iter().enumerate() {
        tracing::debug!("configuration {}: q = {q:?}", k + 1);
        forward_kinematics(&model, &mut data, q);
        let p = data.base_from_tip.translation.vector;
        let r = data.base_from_tip.rotation.to_rotation_matrix();
        let m = r.matrix();
        let mut rot = [0.0; 9];
        for i in 0..3 {
            for j in 0..3 {
                rot[3 * i + j] = m[(i, j)];
            }
        }
        let jac = jacobian_at_tip(&model, &mut data);
        let rows = (0..6)
            .map(|i| (0..n).map(|k| jac[(i, k)]).collect())
            .collect();
        // JSON has no infinity (serde_json writes `null`): refuse instead of printing it.
        if !(p.iter().chain(rot.iter()).all(|v| v.is_finite()) && jac.iter().all(|v| v.is_finite()))
        {
            bail!(
                "configuration {} ({}): forward kinematics is not finite (tip at {:?}); \
                 the arm's offsets or q are too large",
                k + 1,
                q.iter()
                    .map(|v| v.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                [p.x, p.y, p.z]
            );
        }
        let line = KinematicsLine {
            tip_position_m: [p.x, p.y, p.z],
            tip_rotation_rowmajor: rot,
            jacobian_rows_linear_then_angular: rows,
        };
        serde_json::to_writer(&mut out, &line)?;
        out.write_all(b"\n")?;
    }
    out.flush()?;
    Ok(())
}

fn load_model(args: &Args) -> anyhow::Result<ArmModel> {
    if args.robot == "iiwa14" {
        let model = ArmModel::iiwa14();
        for (flag, given, ours) in [
            ("--tip", &args.tip, &model.tip_frame),
            ("--base", &args.base, &model.base_frame),
        ] {
            if let Some(frame) = given
                && frame != ours
            {
                bail!(
                    "{flag} {frame}: the built-in iiwa14 has only base `{}` and tip `{}`; \
                     for other frames load data/robots/iiwa14_drake.urdf",
                    model.base_frame,
                    model.tip_frame
                );
            }
        }
        return Ok(model);
    }
    let options = UrdfOptions {
        base: args.base.clone(),
        tip: args.tip.clone(),
        ..UrdfOptions::default()
    };
    let arm = load_urdf_file(&args.robot, &options)
        .with_context(|| format!("loading robot `{}`", args.robot))?;
    for w in &arm.warnings {
        tracing::warn!("{}: {w}", args.robot);
    }
    Ok(arm.model)
}

/// Values of one configuration: comma- and/or whitespace-separated finite numbers.
fn parse_values(text: &str) -> Result<Vec<f64>, String> {
    let mut values = Vec::new();
    let has_commas = text.contains(',');
    for (field_index, field) in text.split(',').enumerate() {
        let field = field.trim();
        if field.is_empty() {
            if has_commas {
                return Err(format!("empty value in field {}", field_index + 1));
            }
            continue;
        }
        for token in field.split_whitespace() {
            match token.parse::<f64>() {
                Ok(x) if x.is_finite() => values.push(x),
                _ => return Err(format!("bad token `{token}`: not a finite number")),
            }
        }
    }
    if values.is_empty() {
        return Err("no values".into());
    }
    Ok(values)
}

fn check_count(values: &[f64], n: usize) -> Result<(), String> {
    if values.len() == n {
        Ok(())
    } else {
        Err(format!(
            "wrong joint count: expected {n} values, got {}",
            values.len()
        ))
    }
}

fn read_q_file(path: &std::path::Path, n: usize) -> anyhow::Result<Vec<Vec<f64>>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read q-file `{}`", path.display()))?;
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let values = parse_values(line)
            .and_then(|v| check_count(&v, n).map(|()| v))
            .map_err(|e| anyhow::anyhow!("{}:{}: {e}", path.display(), i + 1))?;
        out.push(values);
    }
    if out.is_empty() {
        bail!("{}: no configuration in the file", path.display());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_accept_commas_and_spaces() {
        assert_eq!(parse_values("1, 2,3").unwrap(), [1.0, 2.0, 3.0]);
        assert_eq!(parse_values(" 1 2\t3 ").unwrap(), [1.0, 2.0, 3.0]);
        assert_eq!(parse_values("-1e-3,+2").unwrap(), [-1e-3, 2.0]);
    }

    #[test]
    fn values_reject_bad_tokens() {
        assert!(parse_values("1,x,3").unwrap_err().contains("`x`"));
        assert!(parse_values("1,nan").unwrap_err().contains("`nan`"));
        assert!(parse_values("1,,3").unwrap_err().contains("empty"));
        assert!(parse_values("  ").is_err());
        assert!(check_count(&[1.0], 7).unwrap_err().contains("expected 7"));
    }
}
