// `trifuse info`: what a bag holds.

use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    bag: PathBuf,
}

pub fn run(a: Args) -> Result<()> {
    let i =
        trifuse::bag::info::info(&a.bag).with_context(|| format!("reading {}", a.bag.display()))?;
    match i.files.as_slice() {
        [one] => println!("file:     {}", one.display()),
        files => {
            println!("files:    {} (a split bag)", files.len());
            for f in files {
                let bytes = std::fs::metadata(f).map_or(0, |m| m.len());
                println!("          {} ({bytes} bytes)", f.display());
            }
        }
    }
    println!("duration: {:.3} s", i.duration_s);
    println!("start:    {:.9} s (unix)", i.start_ns as f64 * 1e-9);
    println!(
        "params:   {}",
        if i.has_params {
            "stored (replay uses them)"
        } else {
            "not stored"
        }
    );
    println!("topics:");
    for t in &i.topics {
        println!(
            "  {:<28} {:<36} {:>8} msgs {:>9.2} Hz",
            t.name, t.type_name, t.count, t.rate_hz
        );
    }
    if let Some(d) = i.decoder {
        println!(
            "frames:   {} ok, {} lost, {} CRC errors, {} framing errors, {} out of order, {} bytes skipped of {}",
            d.frames_ok, d.lost_frames, d.crc_errors, d.framing_errors, d.out_of_order, d.skipped_bytes, d.bytes_in
        );
    }
    match (&i.device, i.protocol) {
        (Some(r), _) => {
            let c = r.config;
            println!(
                "board:    protocol {}, firmware {} (build {:08x}), {}, serial {}",
                r.identity.protocol,
                r.identity.firmware_version(),
                r.identity.build_id,
                r.identity.mcu_name(),
                r.identity.serial_text()
            );
            println!(
                "          last reply: {:.2} frames/s, +-{} deg/s, {} taps, magnetometer {:.1} Hz",
                trifuse::core::wire::smpl_prd_rate_hz(c.smpl_prd),
                trifuse::core::wire::sens_avg_range_dps(c.sens_avg).unwrap_or(0),
                1u32 << (c.sens_avg & 7),
                trifuse::core::wire::mag_rate_hz(c.mag_rate)
            );
        }
        (None, Some(v)) => println!("board:    protocol {v} (no reply recorded)"),
        (None, None) => {}
    }
    if let Some(m) = &i.device_record {
        let line: Vec<String> = m.iter().map(|(k, v)| format!("{k} {v}")).collect();
        println!("device:   {}", line.join(", "));
    }
    Ok(())
}
