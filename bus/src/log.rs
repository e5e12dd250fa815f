//! LCM log files, the format of `lcm-logger` and `lcm-logplayer`.
//!
//! A log is a sequence of events, all big-endian: sync word `0xEDA1DA01`
//! (u32), event number (i64), utime (i64, µs), channel length (u32), data
//! length (u32), the channel (no NUL), the data. A reader that meets a bad
//! sync word or an absurd length skips forward to the next sync word, as
//! upstream's reader does, and counts what it skipped.

use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Write};
use std::path::Path;

/// The sync word that starts every event.
pub const SYNC: u32 = 0xEDA1_DA01;
/// Channel names longer than this are taken as corruption.
const CHANNEL_LEN_MAX: u32 = 1024;
/// Events larger than this are taken as corruption.
const DATA_LEN_MAX: u32 = 256 << 20;

/// One log event.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogEvent {
    pub event_number: i64,
    /// Microseconds since the epoch, when the logger received it.
    pub utime: i64,
    pub channel: String,
    pub data: Vec<u8>,
}

/// Writes events with consecutive event numbers.
pub struct LogWriter<W: Write> {
    out: W,
    next_event: i64,
}

impl LogWriter<BufWriter<File>> {
    /// Creates (or truncates) a log file.
    pub fn create(path: &Path) -> io::Result<Self> {
        Ok(LogWriter::new(BufWriter::new(File::create(path)?)))
    }
}

impl<W: Write> LogWriter<W> {
    pub fn new(out: W) -> Self {
        LogWriter { out, next_event: 0 }
    }

    /// Appends one event.
    pub fn write(&mut self, utime: i64, channel: &str, data: &[u8]) -> io::Result<()> {
        let mut head = Vec::with_capacity(28 + channel.len());
        head.extend(SYNC.to_be_bytes());
        head.extend(self.next_event.to_be_bytes());
        head.extend(utime.to_be_bytes());
        head.extend((channel.len() as u32).to_be_bytes());
        head.extend((data.len() as u32).to_be_bytes());
        head.extend(channel.as_bytes());
        self.out.write_all(&head)?;
        self.out.write_all(data)?;
        self.next_event += 1;
        Ok(())
    }

    /// Events written so far.
    pub fn events(&self) -> i64 {
        self.next_event
    }

    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

/// Reads events, resynchronising past corruption.
pub struct LogReader<R: Read> {
    input: R,
    /// Bytes skipped while looking for a sync word.
    pub skipped_bytes: u64,
    /// Places where the reader lost and regained sync.
    pub resyncs: u64,
    /// The file ended inside an event.
    pub truncated: bool,
}

impl LogReader<BufReader<File>> {
    pub fn open(path: &Path) -> io::Result<Self> {
        Ok(LogReader::new(BufReader::new(File::open(path)?)))
    }
}

impl<R: Read> LogReader<R> {
    pub fn new(input: R) -> Self {
        LogReader { input, skipped_bytes: 0, resyncs: 0, truncated: false }
    }

    /// Reads exactly `buf.len()` bytes; `Ok(false)` at a clean or unclean end.
    fn fill(&mut self, buf: &mut [u8]) -> io::Result<bool> {
        let mut got = 0;
        while got < buf.len() {
            match self.input.read(&mut buf[got..]) {
                Ok(0) => {
                    self.truncated |= got > 0;
                    return Ok(false);
                }
                Ok(n) => got += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(true)
    }

    /// Scans to the next sync word; `Ok(false)` at end of file.
    fn sync(&mut self) -> io::Result<bool> {
        let mut word = [0u8; 4];
        if !self.fill(&mut word)? {
            return Ok(false);
        }
        let mut skipped = 0u64;
        while u32::from_be_bytes(word) != SYNC {
            let mut b = [0u8; 1];
            if !self.fill(&mut b)? {
                self.skipped_bytes += skipped + 4;
                self.truncated = false;
                return Ok(false);
            }
            word.rotate_left(1);
            word[3] = b[0];
            skipped += 1;
        }
        if skipped > 0 {
            self.skipped_bytes += skipped;
            self.resyncs += 1;
        }
        Ok(true)
    }

    /// The next event, `None` at the end of the file.
    pub fn next_event(&mut self) -> io::Result<Option<LogEvent>> {
        loop {
            if !self.sync()? {
                return Ok(None);
            }
            let mut head = [0u8; 24];
            if !self.fill(&mut head)? {
                self.truncated = true;
                return Ok(None);
            }
            let event_number = i64::from_be_bytes(head[0..8].try_into().expect("8"));
            let utime = i64::from_be_bytes(head[8..16].try_into().expect("8"));
            let channel_len = u32::from_be_bytes(head[16..20].try_into().expect("4"));
            let data_len = u32::from_be_bytes(head[20..24].try_into().expect("4"));
            if channel_len > CHANNEL_LEN_MAX || data_len > DATA_LEN_MAX {
                self.resyncs += 1;
                self.skipped_bytes += 28;
                continue;
            }
            let mut channel = vec![0u8; channel_len as usize];
            let mut data = vec![0u8; data_len as usize];
            if !self.fill(&mut channel)? || !self.fill(&mut data)? {
                self.truncated = true;
                return Ok(None);
            }
            let channel = String::from_utf8_lossy(&channel).into_owned();
            return Ok(Some(LogEvent { event_number, utime, channel, data }));
        }
    }
}

impl<R: Read> Iterator for LogReader<R> {
    type Item = io::Result<LogEvent>;
    fn next(&mut self) -> Option<Self::Item> {
        self.next_event().transpose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sample() -> Vec<u8> {
        let mut w = LogWriter::new(Vec::new());
        w.write(10, "A", b"one").unwrap();
        w.write(20, "BB", b"").unwrap();
        w.write(30, "A", &[7; 300]).unwrap();
        w.out
    }

    #[test]
    fn writes_the_lcm_layout() {
        let bytes = sample();
        assert_eq!(&bytes[..4], &[0xED, 0xA1, 0xDA, 0x01]);
        assert_eq!(&bytes[4..12], &0i64.to_be_bytes());
        assert_eq!(&bytes[12..20], &10i64.to_be_bytes());
        assert_eq!(&bytes[20..28], &[0, 0, 0, 1, 0, 0, 0, 3]);
        assert_eq!(&bytes[28..32], b"Aone");
    }

    #[test]
    fn reads_back_and_resyncs_past_garbage() {
        let mut bytes = b"garbage!".to_vec();
        let good = sample();
        bytes.extend(&good[..31]); // half an event
        bytes.extend(&good);
        let mut r = LogReader::new(&bytes[..]);
        let events: Vec<LogEvent> = r.by_ref().map(Result::unwrap).collect();
        // The half event's sync word is found, its lengths are read, and it
        // swallows bytes of the next event: what follows is still recovered.
        assert!(events.len() >= 3, "{events:?}");
        let last = events.last().unwrap();
        assert_eq!((last.utime, last.channel.as_str(), last.data.len()), (30, "A", 300));
        assert!(r.resyncs >= 1 && r.skipped_bytes >= 8);
    }

    #[test]
    fn reports_a_truncated_tail() {
        let good = sample();
        let mut r = LogReader::new(&good[..good.len() - 10]);
        assert_eq!(r.by_ref().count(), 2);
        assert!(r.truncated);
    }

    proptest! {
        #[test]
        fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
            let mut r = LogReader::new(&bytes[..]);
            for e in r.by_ref() { prop_assert!(e.is_ok()); }
        }
    }
}
