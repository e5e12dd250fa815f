//! Waiting for a datagram with sub-millisecond timeouts.
//!
//! `SO_RCVTIMEO` (std's `set_read_timeout`) is rounded up to the kernel's
//! jiffies: 4 ms at HZ=250, which capped a 1 kHz loop at about 250 Hz
//! (measured). `ppoll(2)` takes a timespec and uses high-resolution timers.

use std::net::UdpSocket;
use std::os::fd::AsRawFd;
use std::time::Duration;

/// Waits up to `timeout` for `socket` to have a datagram; true if it has.
pub fn readable(socket: &UdpSocket, timeout: Duration) -> bool {
    let mut fd = libc::pollfd { fd: socket.as_raw_fd(), events: libc::POLLIN, revents: 0 };
    let ts =
        libc::timespec { tv_sec: timeout.as_secs() as libc::time_t, tv_nsec: timeout.subsec_nanos() as libc::c_long };
    // SAFETY: one valid pollfd, a valid timespec, no signal mask.
    let n = unsafe { libc::ppoll(&mut fd, 1, &ts, std::ptr::null()) };
    n > 0 && fd.revents & (libc::POLLIN | libc::POLLERR) != 0
}
