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
    let out = Command::new("unshare")
        .env("TRIFUSE_IN_NETNS", "1")
        .args(["-n", "sh", "-c", setup])
        .arg(&exe)
        .args([test_name, "--exact", "--include-ignored", "--nocapture", "--test-threads=1"])
        .stderr(std::process::Stdio::inherit())
        .output()
        .expect("unshare (util-linux) must be installed; DDS tests refuse to run outside a private network namespace");
    let stdout = String::from_utf8_lossy(&out.stdout);
    print!("{stdout}");
    assert!(
        out.status.success(),
        "{test_name} failed inside its private network namespace"
    );
    if let Err(e) = ran_exactly_one(&stdout) {
        panic!("{test_name}: {e}");
    }
    false
}

/// The re-executed binary's summary must say it ran one test and it passed: a name that
/// matches no test (a renamed test calling this with its old name) runs nothing, exits 0,
/// and would pass without testing anything.
pub fn ran_exactly_one(stdout: &str) -> Result<(), String> {
    let summary = stdout
        .lines()
        .rev()
        .find(|l| l.starts_with("test result:"))
        .ok_or("the re-executed test printed no result")?;
    if summary.contains(" 1 passed;") && summary.contains(" 0 failed;") {
        Ok(())
    } else {
        Err(format!(
            "the re-executed run did not run exactly this one test (is the name passed to enter_private_netns the test's own?): {summary}"
        ))
    }
}
