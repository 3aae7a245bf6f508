// `trifuse eval`: a filter scored on trial files with ground truth (`offline::eval`).

use super::context::Ctx;
use anyhow::{bail, Context, Result};
use std::io::Write;
use std::path::PathBuf;
use trifuse::offline::eval::{report_json, report_table, svg_plot, TrialReport};

#[derive(clap::Args)]
pub struct Args {
    /// Filter: kalman or complementary (the seed's); default: the `filter` parameter
    /// (kalman unless --params-file says otherwise); parameters from --params-file.
    #[arg(long)]
    filter: Option<String>,
    /// Gyro + accelerometer only; one heading offset per trial is removed.
    #[arg(long = "6d")]
    six_d: bool,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Score the offline smoother (forward and backward Kalman filters: it uses the
    /// future too), for recordings.
    #[arg(long)]
    offline: bool,
    /// Write an error-over-time SVG per trial into this folder.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// Write each trial's estimate as DIR/<trial>.csv (w,x,y,z per input sample).
    #[arg(long)]
    export: Option<PathBuf>,
    /// ROS 2 parameter file (the filter parameters).
    #[arg(long)]
    params_file: Option<PathBuf>,
    #[arg(required = true)]
    trials: Vec<PathBuf>,
}

fn export_csv(
    dir: &std::path::Path,
    name: &str,
    est: &trifuse::offline::eval::Estimate,
) -> Result<()> {
    let f = dir.join(format!("{name}.csv"));
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(&f).with_context(|| format!("creating {}", f.display()))?,
    );
    writeln!(w, "w,x,y,z")?;
    for q in &est.orientation {
        writeln!(w, "{},{},{},{}", q.w, q.i, q.j, q.k)?;
    }
    Ok(())
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    let mut params = ctx.load_params(a.params_file.as_ref())?;
    // The filter is chosen as the node chooses it: the `filter` parameter.
    if let Some(f) = &a.filter {
        params
            .set_filter(f)
            .map_err(|e| anyhow::anyhow!("--filter {f}: {e}"))?;
    }
    let kind = params.settings().pipeline.filter.kind;
    if a.offline && a.filter.is_some() && kind != trifuse::core::fusion::FilterKind::Kalman {
        bail!(
            "--offline smooths with the Kalman filter; --filter {} cannot be smoothed",
            kind.name()
        );
    }
    let filter = if a.offline {
        "offline_kalman".to_string()
    } else {
        kind.name().to_string()
    };
    let cfg = params.pipeline_config();
    for d in a.plots.iter().chain(a.export.iter()) {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    let mut reports = Vec::new();
    for (i, path) in a.trials.iter().enumerate() {
        eprint!(
            "\reval: [{}/{}] {:<60}",
            i + 1,
            a.trials.len(),
            path.display()
        );
        let t = trifuse::offline::trial::load(path)
            .with_context(|| format!("reading trial {}", path.display()))?;
        let est = if a.offline {
            trifuse::offline::eval::run_offline(&t, cfg.filter.kalman, a.six_d)
        } else {
            trifuse::offline::eval::run(&t, cfg.filter.build(), a.six_d)
        };
        if let Some(d) = &a.export {
            export_csv(d, &t.name, &est)?;
        }
        let r = TrialReport::from_estimate(&t, &est, a.six_d);
        if let Some(d) = &a.plots {
            let f = d.join(format!("{}.svg", t.name));
            std::fs::write(&f, svg_plot(&r.score))
                .with_context(|| format!("writing {}", f.display()))?;
        }
        reports.push(r);
    }
    eprintln!();
    for w in reports.iter().flat_map(|r| r.warnings()) {
        eprintln!("trifuse: warning: {w}");
    }
    if a.json {
        println!("{}", report_json(&filter, a.six_d, &reports));
    } else {
        println!("{}", report_table(&reports));
    }
    let unscored: Vec<&str> = reports
        .iter()
        .filter(|r| r.unscored())
        .map(|r| r.score.name.as_str())
        .collect();
    if !unscored.is_empty() {
        bail!(
            "no score for {} (no ground truth while moving)",
            unscored.join(", ")
        );
    }
    Ok(())
}
