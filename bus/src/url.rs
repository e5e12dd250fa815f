//! `udpm://` URLs, as LCM writes them.

use crate::BusError;
use std::net::Ipv4Addr;
use std::str::FromStr;

/// Upstream LCM's default: host-local multicast (`ttl=0`).
pub const DEFAULT_URL: &str = "udpm://239.255.76.67:7667?ttl=0";
/// The environment variable LCM reads for its URL.
pub const URL_ENV: &str = "LCM_DEFAULT_URL";

/// A parsed `udpm://GROUP:PORT?ttl=N&recv_buf_size=B&max_message_bytes=M` URL
/// (`max_message_bytes` is bound's own: the largest fragmented message it reassembles).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LcmUrl {
    pub group: Ipv4Addr,
    pub port: u16,
    /// Multicast TTL: 0 keeps traffic on this host, 1 puts it on the LAN.
    pub ttl: u32,
    /// Kernel receive buffer to ask for, bytes (capped by `net.core.rmem_max`).
    pub recv_buf_size: Option<usize>,
    /// Largest fragmented message to reassemble, bytes (default 1 MiB).
    pub max_message_bytes: Option<usize>,
}

impl LcmUrl {
    /// `--lcm-url` if given, else `$LCM_DEFAULT_URL`, else [`DEFAULT_URL`].
    pub fn resolve(cli: Option<&str>) -> Result<LcmUrl, BusError> {
        let env = std::env::var(URL_ENV).ok().filter(|s| !s.is_empty());
        cli.map(str::to_string).or(env).unwrap_or_else(|| DEFAULT_URL.to_string()).parse()
    }
}

impl std::fmt::Display for LcmUrl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "udpm://{}:{}?ttl={}", self.group, self.port, self.ttl)?;
        if let Some(b) = self.recv_buf_size {
            write!(f, "&recv_buf_size={b}")?;
        }
        if let Some(m) = self.max_message_bytes {
            write!(f, "&max_message_bytes={m}")?;
        }
        Ok(())
    }
}

impl FromStr for LcmUrl {
    type Err = BusError;

    fn from_str(url: &str) -> Result<LcmUrl, BusError> {
        let bad = |why: &str| BusError::BadUrl { url: url.to_string(), why: why.to_string() };
        let Some(rest) = url.strip_prefix("udpm://") else {
            let provider = url.split("://").next().unwrap_or(url);
            return Err(bad(&format!(
                "provider '{provider}' is not supported; bound speaks udpm:// (e.g. {DEFAULT_URL})"
            )));
        };
        let (addr, query) = rest.split_once('?').unwrap_or((rest, ""));
        let (host, port) = match addr.split_once(':') {
            Some((h, p)) => (h, p.parse::<u16>().map_err(|_| bad("port is not a number 0-65535"))?),
            None => (addr, 7667),
        };
        let host = if host.is_empty() { "239.255.76.67" } else { host };
        let group: Ipv4Addr = host.parse().map_err(|_| bad("group is not an IPv4 address"))?;
        if !group.is_multicast() {
            return Err(bad("group must be a multicast address (224.0.0.0/4)"));
        }
        let mut parsed = LcmUrl { group, port, ttl: 0, recv_buf_size: None, max_message_bytes: None };
        for pair in query.split('&').filter(|p| !p.is_empty()) {
            let (k, v) = pair.split_once('=').ok_or_else(|| bad("options are key=value"))?;
            match k {
                "ttl" => parsed.ttl = v.parse().ok().filter(|t| *t <= 255).ok_or_else(|| bad("ttl must be 0-255"))?,
                "recv_buf_size" => {
                    parsed.recv_buf_size = Some(v.parse().map_err(|_| bad("recv_buf_size must be a byte count"))?)
                }
                "max_message_bytes" => {
                    let m: usize = v.parse().map_err(|_| bad("max_message_bytes must be a byte count"))?;
                    if m == 0 || m > crate::wire::MESSAGE_MAX {
                        return Err(bad(&format!("max_message_bytes must be 1..{}", crate::wire::MESSAGE_MAX)));
                    }
                    parsed.max_message_bytes = Some(m);
                }
                other => {
                    return Err(bad(&format!(
                        "unknown option '{other}' (known: ttl, recv_buf_size, max_message_bytes)"
                    )))
                }
            }
        }
        Ok(parsed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_lcm_urls() {
        let u: LcmUrl = DEFAULT_URL.parse().unwrap();
        assert_eq!((u.group, u.port, u.ttl), (Ipv4Addr::new(239, 255, 76, 67), 7667, 0));
        let u: LcmUrl = "udpm://239.1.2.3:9000?ttl=1&recv_buf_size=2097152".parse().unwrap();
        assert_eq!((u.port, u.ttl, u.recv_buf_size), (9000, 1, Some(2097152)));
        assert_eq!(u.to_string().parse::<LcmUrl>().unwrap(), u);
    }

    #[test]
    fn rejects_bad_urls_clearly() {
        let e = |s: &str| s.parse::<LcmUrl>().unwrap_err().to_string();
        assert!(e("tcpq://localhost:7700").contains("not supported"));
        assert!(e("udpm://10.0.0.1:7667").contains("multicast"));
        assert!(e("udpm://239.255.76.67:x").contains("port"));
        assert!(e("udpm://239.255.76.67:7667?ttl=900").contains("ttl"));
        assert!(e("udpm://239.255.76.67:7667?foo=1").contains("unknown option"));
    }
}
