// `trifuse allan`: the Allan deviation of a still recording (`offline::allan_report`).

use super::context::Ctx;
use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use trifuse::offline::allan_report::{AllanReport, Averaging};

#[derive(clap::Args)]
pub struct Args {
    /// Bag (.mcap or rosbag2 directory) or trial file (.csv / .csv.gz).
    input: PathBuf,
    /// Write allan_gyro.svg and allan_accel.svg (log-log plots) into this folder.
    #[arg(long)]
    plots: Option<PathBuf>,
    #[arg(long)]
    params_file: Option<PathBuf>,
}

pub fn run(ctx: &Ctx, a: Args) -> Result<()> {
    let input = &a.input;
    let name = input.to_string_lossy();
    let is_trial = name.ends_with(".csv") || name.ends_with(".csv.gz");
    let (rate_hz, gyr, acc) = if is_trial {
        let t = trifuse::offline::trial::load(input)
            .with_context(|| format!("reading the trial {}", input.display()))?;
        (
            t.rate_hz,
            t.samples.iter().map(|s| s.gyr_rad_s).collect::<Vec<_>>(),
            t.samples.iter().map(|s| s.acc_m_s2).collect::<Vec<_>>(),
        )
    } else {
        let params = ctx.load_params(a.params_file.as_ref())?;
        let s = trifuse::offline::calibrate::samples(input, &params)
            .with_context(|| format!("reading {}", input.display()))?;
        (
            trifuse::core::wire::NOMINAL_FRAME_RATE_HZ,
            s.iter().map(|x| x.1).collect(),
            s.iter().map(|x| x.2).collect(),
        )
    };
    if gyr.len() < 100 {
        bail!(
            "{}: {} samples; the Allan deviation needs a still recording of some seconds at least",
            input.display(),
            gyr.len()
        );
    }
    let r = AllanReport::compute(rate_hz, &gyr, &acc);
    println!(
        "allan: {} samples at {rate_hz} Hz ({:.0} s) from {}",
        r.samples,
        r.duration_s(),
        input.display()
    );
    println!("{}", r.table());
    match r.averaging() {
        Averaging::Moving { best_s } => bail!(
            "{}: the gyro's Allan deviation is smallest at {best_s:.2} s, so the recording is not at rest (motion dominates); record the board still for minutes and run allan again",
            input.display()
        ),
        Averaging::Seconds { best_s, limit_s } => println!(
            "allan: average the gyro offset for about {best_s:.0} s (gyro_offset_window_s); the recording sets the upper limit ({limit_s:.0} s)"
        ),
        Averaging::Unknown => {}
    }
    if let Some(dir) = a.plots {
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let (gyro, accel) = r.svgs(&input.display().to_string());
        let p = dir.join("allan_gyro.svg");
        std::fs::write(&p, gyro).with_context(|| format!("writing {}", p.display()))?;
        let p2 = dir.join("allan_accel.svg");
        std::fs::write(&p2, accel).with_context(|| format!("writing {}", p2.display()))?;
        println!("allan: wrote {} and {}", p.display(), p2.display());
    }
    Ok(())
}
