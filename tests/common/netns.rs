//! The network rule: every test that opens a DDS participant runs in a private network
//! namespace with multicast on loopback.

use std::process::Command;

/// True when this process sees no network interface but loopback (a private namespace).
pub fn in_private_netns() -> bool {
    // /proc/self/net follows the network namespace (/sys/class/net follows the mount).
    match std::fs::read_to_string("/proc/self/net/dev") {
        Ok(t) => t.lines().skip(2).all(|l| l.trim_start().starts_with("lo:")),
        Err(_) => false,
    }
}

/// Runs `test_name` of this test binary again inside a fresh network namespace with
/// multicast on loopback, so DDS discovery can never leave the machine. Returns true
/// when the caller is already inside one and should do the work itself.
pub fn enter_private_netns(test_name: &str) -> bool {
    if in_private_netns() {
        return true;
    }
    assert!(
        std::env::var_os("TRIFUSE_IN_NETNS").is_none(),
        "re-executed but still not in a private network namespace"
    );
    let exe = std::env::current_exe().expect("test binary path");
    let setup = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && exec \"$0\" \"$@\"";
    let status = Command::new("unshare")
        .env("TRIFUSE_IN_NETNS", "1")
        .args(["-n", "sh", "-c", setup])
        .arg(&exe)
        .args([test_name, "--exact", "--include-ignored", "--nocapture", "--test-threads=1"])
        .status()
        .expect("unshare (util-linux) must be installed; DDS tests refuse to run outside a private network namespace");
    assert!(
        status.success(),
        "{test_name} failed inside its private network namespace"
    );
    false
}
