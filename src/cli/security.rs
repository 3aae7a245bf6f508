//! `trifuse security`: an SROS2 keystore without ROS (`ros::keystore`), with sros2's
//! verbs and layout. The domain of the governance and permissions is `ROS_DOMAIN_ID`
//! (0 unset), as sros2 takes it.

use anyhow::Result;
use std::path::PathBuf;

// The verbs are sros2's (`ros2 security create-keystore`, ...).
#[allow(clippy::enum_variant_names)]
#[derive(clap::Subcommand)]
pub enum Cmd {
    /// A new keystore: the CA and the signed governance.
    CreateKeystore { dir: PathBuf },
    /// An enclave (e.g. /trifuse): its key, certificate and allow-all permissions.
    CreateEnclave { dir: PathBuf, name: String },
    /// An enclave's permissions from an sros2 policy file (config/trifuse_policy.xml
    /// grants the node's topics and services).
    CreatePermission {
        dir: PathBuf,
        name: String,
        policy: PathBuf,
    },
}

fn domain() -> Result<u16> {
    Ok(trifuse::ros::node::domain_id_from_env()?)
}

#[cfg(feature = "security")]
pub fn run(cmd: Cmd) -> Result<()> {
    use anyhow::Context;
    use trifuse::ros::keystore as ks;
    let d = domain()?;
    match cmd {
        Cmd::CreateKeystore { dir } => {
            ks::create_keystore(&dir, d).context("creating the keystore")?;
            println!("keystore {} (domain {d})", dir.display());
        }
        Cmd::CreateEnclave { dir, name } => {
            let e = ks::create_enclave(&dir, &name, d)
                .with_context(|| format!("creating enclave {name}"))?;
            println!("enclave {name}: {}", e.display());
        }
        Cmd::CreatePermission { dir, name, policy } => {
            let text = std::fs::read_to_string(&policy)
                .with_context(|| format!("reading the policy {}", policy.display()))?;
            let p = ks::create_permission(&dir, &name, &text, d)
                .with_context(|| format!("permissions of {name} from {}", policy.display()))?;
            println!("permissions of {name}: {}", p.display());
        }
    }
    Ok(())
}

#[cfg(not(feature = "security"))]
pub fn run(_: Cmd) -> Result<()> {
    domain()?;
    anyhow::bail!("this trifuse was built without DDS Security (cargo feature `security`)")
}
