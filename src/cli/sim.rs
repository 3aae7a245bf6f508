// `trifuse sim`: the virtual board's byte stream to a pseudo-terminal or a file, or the
// firmware-in-the-loop stimulus.

use super::context::find_scenario;
use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::time::Duration;
use trifuse::core::board::BoardModel;
use trifuse::sim::io::{stream_until, write_stimulus, LinkFaults, Unheard};
use trifuse::sim::{scenario, SensorModel, VirtualBoard};

#[derive(clap::Args)]
pub struct Args {
    /// Motion scenario (see --list).
    #[arg(long, default_value = "seed_tilt")]
    scenario: String,
    /// Seconds of data (default: the scenario's length).
    #[arg(long)]
    duration: Option<f64>,
    /// List the scenarios and exit.
    #[arg(long)]
    list: bool,
    /// Create a pseudo-terminal and print its path.
    #[arg(long, conflicts_with = "out")]
    pty: bool,
    /// Write the byte stream to this file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Pace: 1 = real time, 0 = as fast as possible (default 1 for --pty, 0 for --out).
    #[arg(long)]
    speed: Option<f64>,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Corrupt the link: bit errors, dropped bytes, noise bursts, outages.
    #[arg(long)]
    corrupt: bool,
    /// The board's EEPROM is worn out: it refuses every SET_* command with NACK EEPROM,
    /// as the firmware does once a byte no longer reads back (`--pty` only)
    #[arg(long)]
    eeprom_fault: bool,
    /// Write the firmware-in-the-loop stimulus instead: one line per sample with the
    /// ADIS16350 words (gyro xyz, accel xyz, temp, diag) and the SET and RESET codes.
    #[arg(long, conflicts_with_all = ["pty", "out"])]
    stimulus: Option<PathBuf>,
    /// Frames per second of the board (819.2; the 460800-baud line carries 1123.9).
    #[arg(long, default_value_t = trifuse::core::wire::NOMINAL_FRAME_RATE_HZ)]
    frame_rate: f64,
}

pub fn run(a: Args) -> Result<()> {
    let faults = a.corrupt.then(LinkFaults::corrupted);
    if !(1.0..=5000.0).contains(&a.frame_rate) {
        bail!(
            "--frame-rate {}: must be within 1..5000 frames/s",
            a.frame_rate
        );
    }
    if a.list {
        for s in scenario::all() {
            println!("{:<18} {}", s.name, s.description);
        }
        return Ok(());
    }
    let sc = find_scenario(&a.scenario)?;
    let mut vb = VirtualBoard::new(sc, SensorModel::default(), BoardModel::default(), a.seed)
        .with_frame_rate(a.frame_rate);
    let frames = (a.duration.unwrap_or(vb.trajectory().duration_s()) * a.frame_rate).round() as u64;
    trifuse::edge::signals::install();
    let create = |path: &PathBuf| {
        std::fs::File::create(path)
            .map(std::io::BufWriter::new)
            .with_context(|| format!("creating {}", path.display()))
    };
    if let Some(path) = a.stimulus {
        write_stimulus(&mut vb, frames, &mut create(&path)?)
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!(
            "sim: {frames} samples of stimulus written to {}",
            path.display()
        );
        return Ok(());
    }
    if let Some(path) = a.out {
        let n = stream_until(
            &mut vb,
            frames,
            a.speed.unwrap_or(0.0),
            &mut create(&path)?,
            None,
            faults,
            None,
            &trifuse::edge::signals::stop_requested,
        )
        .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("sim: {n} frames written to {}", path.display());
        return Ok(());
    }
    if !a.pty {
        bail!("give --pty or --out FILE");
    }
    let (mut master, slave) = serialport::TTYPort::pair().context("creating a pseudo-terminal")?;
    let name = serialport::SerialPort::name(&slave).unwrap_or_default();
    println!("{name}");
    eprintln!(
        "sim: virtual board on {name}: trifuse run --port {name} (it keeps sending until Ctrl-C or --duration, whether anyone reads)"
    );
    // A write that cannot go out at once is dropped (nobody reads): keep the pace.
    serialport::SerialPort::set_timeout(&mut master, Duration::from_millis(1))
        .context("setting the pseudo-terminal's timeout")?;
    // The host's commands come back on the same terminal: a v2 board answers them.
    let mut input = master
        .try_clone_native()
        .context("opening the pseudo-terminal for the host's commands")?;
    serialport::SerialPort::set_timeout(&mut input, Duration::ZERO)
        .context("setting the pseudo-terminal's timeout")?;
    let mut out = Unheard::new(master);
    let mut device = trifuse::sim::device::DeviceModel::default();
    device.eeprom_fault = a.eeprom_fault;
    let mut read = |b: &mut [u8]| std::io::Read::read(&mut input, b).unwrap_or(0);
    vb = vb.with_protocol(trifuse::core::wire::PROTOCOL_V2);
    let n = stream_until(
        &mut vb,
        frames,
        a.speed.unwrap_or(1.0),
        &mut out,
        None,
        faults,
        Some(trifuse::sim::io::Commands {
            device: &mut device,
            read: &mut read,
        }),
        &trifuse::edge::signals::stop_requested,
    )
    .context("writing to the pseudo-terminal")?;
    eprintln!(
        "sim: {n} frames sent, {} bytes dropped while nobody read",
        out.dropped_bytes
    );
    // Let the reader drain before the terminal disappears.
    std::thread::sleep(Duration::from_millis(500));
    drop(slave);
    Ok(())
}
