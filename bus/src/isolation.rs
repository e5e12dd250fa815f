//! Private network namespaces: multicast that cannot leave.
//!
//! `unshare -n` gives a process a network of its own with only a loopback
//! device; bringing `lo` up and routing `224.0.0.0/4` to it is all LCM
//! needs. Nothing sent there reaches the host's network, and two such
//! namespaces never hear each other.

use std::path::Path;
use std::process::Command;

/// Set inside a namespace that bound made, so it is not made twice.
pub const ISOLATED_ENV: &str = "BOUND_ISOLATED";

/// The shell lines that prepare a fresh namespace for LCM.
pub const SETUP: &str = "ip link set lo up && ip route add 224.0.0.0/4 dev lo";

/// True when this process's network has no interface but loopback, so no
/// packet it sends can leave the machine: the state of a namespace made by
/// `./bound test`, `--isolated` or a test. (Reading PID 1's namespace for a
/// comparison needs privileges a sandbox may not grant; this does not.)
pub fn in_private_netns() -> bool {
    match std::fs::read_to_string("/proc/self/net/dev") {
        Ok(dev) => interfaces(&dev).all(|name| name == "lo"),
        Err(_) => false,
    }
}

/// Interface names in the text of `/proc/net/dev` (two header lines, then `name: counters`).
fn interfaces(dev: &str) -> impl Iterator<Item = &str> {
    dev.lines().skip(2).filter_map(|l| l.split_once(':')).map(|(name, _)| name.trim())
}

/// A command that runs `program args` in a new private network namespace.
/// As root it uses `unshare -n`; otherwise `unshare -rn` (a user namespace
/// where the caller is root), which works where unprivileged user
/// namespaces are allowed.
pub fn isolated_command(program: &Path, args: &[String]) -> Command {
    // SAFETY: geteuid has no preconditions and cannot fail.
    let root = unsafe { libc::geteuid() } == 0;
    let mut cmd = Command::new("unshare");
    cmd.arg(if root { "-n" } else { "-rn" });
    cmd.args(["--", "sh", "-c", &format!("{SETUP} && exec \"$0\" \"$@\"")]);
    cmd.arg(program).args(args);
    cmd.env(ISOLATED_ENV, "1");
    cmd
}

/// Panics with instructions when called outside a private network namespace.
/// Tests that put traffic on the bus call this first.
pub fn require_private_netns() {
    assert!(
        in_private_netns(),
        "this test sends LCM multicast and must run in a private network namespace: \
         run it through `./bound test` (or `unshare -n sh -c '{SETUP} && cargo test'`)"
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_interface_names() {
        let dev = "Inter-|   Receive\n face |bytes\n    lo: 1 2 3\n  eth0: 4 5 6\n";
        assert_eq!(interfaces(dev).collect::<Vec<_>>(), ["lo", "eth0"]);
    }
}
