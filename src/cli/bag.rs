// `trifuse bag ...`: bag maintenance.

use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Subcommand)]
pub enum Cmd {
    /// Salvage every complete chunk of a bag that was cut off (power loss, SIGKILL).
    Recover { input: PathBuf, output: PathBuf },
}

pub fn run(cmd: Cmd) -> Result<()> {
    match cmd {
        Cmd::Recover { input, output } => {
            let (n, bad) = trifuse::bag::reader::recover(&input, &output)
                .with_context(|| format!("recovering {}", input.display()))?;
            println!("recover: {n} messages saved to {}", output.display());
            if bad > 0 {
                println!("recover: {bad} chunks kept although their CRC disagrees: a message in each may be damaged");
            }
            Ok(())
        }
    }
}
