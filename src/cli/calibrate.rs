// `trifuse calibrate gyro|temp|mag`: a calibration file from recorded bags
// (`offline::calibrate`).

use super::context::Ctx;
use anyhow::{Context, Result};
use std::path::PathBuf;
use trifuse::core::calib::Calibration;
use trifuse::edge::files::{load_calibration, save_calibration};

#[derive(clap::Subcommand)]
pub enum Cmd {
    /// Gyro offset from a standstill recording (seed section 2): the mean over the
    /// averaging time that minimises the gyro's Allan deviation, at the recording's end.
    Gyro {
        #[command(flatten)]
        common: Common,
        /// Average the last this many seconds instead, s.
        #[arg(long)]
        window: Option<f64>,
    },
    /// Temperature coefficients (seed eq. 1 and 3) from a still warm-up or cool-down.
    Temp {
        #[command(flatten)]
        common: Common,
    },
    /// Magnetometer hard and soft iron (ellipsoid fit) from a recording turned through
    /// every orientation (try `trifuse demo --scenario iron_tumble`).
    Mag {
        #[command(flatten)]
        common: Common,
    },
}

#[derive(clap::Args)]
pub struct Common {
    bag: PathBuf,
    /// Calibration file to write (updated if it exists).
    #[arg(long, default_value = "trifuse_calibration.yaml")]
    out: PathBuf,
    #[arg(long)]
    params_file: Option<PathBuf>,
}

fn v(x: nalgebra::Vector3<f64>) -> Vec<f64> {
    vec![x.x, x.y, x.z]
}

pub fn run(ctx: &Ctx, cmd: Cmd) -> Result<()> {
    let c = match &cmd {
        Cmd::Gyro { common, .. } | Cmd::Temp { common } | Cmd::Mag { common } => common,
    };
    let (bag, out) = (&c.bag, &c.out);
    let params = ctx.load_params(c.params_file.as_ref())?;
    let mut cal = if out.exists() {
        load_calibration(out).context("updating the calibration file")?
    } else {
        Calibration::new()
    };
    match cmd {
        Cmd::Gyro { window, .. } => {
            let g = trifuse::offline::calibrate::gyro_offset(bag, &params, window)
                .with_context(|| format!("calibrating the gyro from {}", bag.display()))?;
            let why = match g.best_tau_s {
                // The curve ends at half the recording: a minimum there means the
                // deviation was still falling.
                Some(t) if t >= 0.4 * g.recording_s => format!(
                    "the Allan deviation still falls at {t:.1} s, its longest time: all of it is averaged, and a longer standstill gives a better offset"
                ),
                Some(t) => format!("the Allan deviation's minimum at {t:.1} s"),
                None => "--window".to_string(),
            };
            println!(
                "calibrate gyro: offset {:.5} {:.5} {:.5} deg/s (standard error {:.5} deg/s) from the last {:.1} s ({} samples; {why})",
                g.offset_rad_s.x.to_degrees(),
                g.offset_rad_s.y.to_degrees(),
                g.offset_rad_s.z.to_degrees(),
                g.standard_error_rad_s.max().to_degrees(),
                g.window_s,
                g.samples
            );
            cal.gyro_offset_rad_s = Some(v(g.offset_rad_s));
        }
        Cmd::Temp { .. } => {
            let f = trifuse::offline::calibrate::temperature(bag, &params).with_context(|| {
                format!("fitting temperature coefficients from {}", bag.display())
            })?;
            let c = f.coefficients;
            println!(
                "calibrate temp: over {:.1}..{:.1} degC: gyro {:.5} {:.5} {:.5} deg/s/degC, accel {:.4} {:.4} {:.4} mg/degC; gyro fit residual {:.4} deg/s rms",
                f.span_c.0,
                f.span_c.1,
                c.gyr_rad_s_per_c.x.to_degrees(),
                c.gyr_rad_s_per_c.y.to_degrees(),
                c.gyr_rad_s_per_c.z.to_degrees(),
                c.acc_m_s2_per_c.x / 9.80665e-3,
                c.acc_m_s2_per_c.y / 9.80665e-3,
                c.acc_m_s2_per_c.z / 9.80665e-3,
                f.gyr_residual_rms_rad_s.max().to_degrees()
            );
            cal.gyro_temp_coeff_rad_s_per_c = Some(v(c.gyr_rad_s_per_c));
            cal.accel_temp_coeff_m_s2_per_c = Some(v(c.acc_m_s2_per_c));
        }
        Cmd::Mag { .. } => {
            let f = trifuse::offline::calibrate::magnetometer(bag, &params)
                .with_context(|| format!("fitting the magnetometer iron from {}", bag.display()))?;
            let h = f.hard_iron_t * 1e6;
            println!(
                "calibrate mag: {} samples (coverage {:.2}): hard iron {:.3} {:.3} {:.3} uT, field {:.2} uT, fit residual {:.3} % rms",
                f.samples,
                f.coverage,
                h.x,
                h.y,
                h.z,
                f.radius_t * 1e6,
                f.residual_rms * 100.0
            );
            println!("calibrate mag: soft iron {:.5}", f.soft_iron);
            cal.mag_hard_iron_t = Some(v(f.hard_iron_t));
            cal.mag_soft_iron = Some(f.soft_iron.transpose().as_slice().to_vec());
        }
    }
    save_calibration(&cal, out).context("writing the calibration file")?;
    println!(
        "calibrate: wrote {} (set calibration_file to use it)",
        out.display()
    );
    Ok(())
}
