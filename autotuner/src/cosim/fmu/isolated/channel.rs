//! One end of the tuner-worker socket: whole frames out and in, with a deadline.
//!
//! A reader that waits for an answer first **spins** for [`SPIN`], yielding its core at each
//! empty read, and only then sleeps in the kernel. On this machine's virtual cores a thread
//! that sleeps takes tens of microseconds to wake on another core: measured, a pythonfmu plant
//! tuned in one worker took 29 s where the same job in-process took 13 s, and 19 s with tuner and
//! worker pinned to one core (`docs/performance.md`, "Isolated plants"). Spinning keeps both
//! ends awake across the few microseconds between a period's request and its answer.

use super::wire::whole_frame;
use std::io::{self, ErrorKind, Read, Write};
use std::os::unix::net::UnixStream;
use std::time::{Duration, Instant};

/// How long a reader spins before it sleeps: longer than a plant's step, shorter than what a
/// waiting core would burn noticeably between runs.
pub(super) const SPIN: Duration = Duration::from_millis(1);

/// A socket end that sends and receives whole frames.
pub(super) struct Channel {
    stream: UnixStream,
    /// Bytes received and not yet handed out: `buf[start..end]`.
    buf: Vec<u8>,
    start: usize,
    end: usize,
}

impl Channel {
    /// The socket, switched to non-blocking reads and writes (sleeps are explicit, with a
    /// timeout).
    pub(super) fn new(stream: UnixStream) -> io::Result<Self> {
        stream.set_nonblocking(true)?;
        Ok(Channel {
            stream,
            buf: vec![0; 1 << 16],
            start: 0,
            end: 0,
        })
    }

    /// Closes both directions (the other end reads the end of the stream).
    pub(super) fn shutdown(&self) {
        let _ = self.stream.shutdown(std::net::Shutdown::Both);
    }

    /// Sends `bytes` whole, by `deadline` if one is given (else `TimedOut`).
    pub(super) fn send(&mut self, mut bytes: &[u8], deadline: Option<Instant>) -> io::Result<()> {
        while !bytes.is_empty() {
            match self.stream.write(bytes) {
                Ok(0) => return Err(ErrorKind::WriteZero.into()),
                Ok(n) => bytes = &bytes[n..],
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    // The other end is not reading (a full socket buffer): wait for it.
                    if deadline.is_some_and(|d| Instant::now() >= d) {
                        return Err(ErrorKind::TimedOut.into());
                    }
                    std::thread::sleep(Duration::from_micros(100));
                }
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }

    /// The next frame's body into `body`: `Ok(false)` if the other end closed the stream before
    /// a frame, `TimedOut` if none came by `deadline`, `UnexpectedEof` if it closed inside one,
    /// `InvalidData` for a length outside the frame limits.
    pub(super) fn recv(&mut self, body: &mut Vec<u8>, deadline: Option<Instant>) -> io::Result<bool> {
        let spin_until = Instant::now() + SPIN;
        loop {
            if let Some(n) = whole_frame(&self.buf[self.start..self.end])? {
                body.clear();
                body.extend_from_slice(&self.buf[self.start + 4..self.start + n]);
                self.start += n;
                if self.start == self.end {
                    (self.start, self.end) = (0, 0);
                }
                return Ok(true);
            }
            self.make_room();
            match self.read_some(spin_until, deadline)? {
                0 if self.start == self.end => return Ok(false),
                0 => return Err(ErrorKind::UnexpectedEof.into()),
                n => self.end += n,
            }
        }
    }

    /// Room after `end` for at least the rest of the frame being received.
    fn make_room(&mut self) {
        if self.start > 0 {
            self.buf.copy_within(self.start..self.end, 0);
            (self.start, self.end) = (0, self.end - self.start);
        }
        if self.end == self.buf.len() {
            self.buf.resize(self.buf.len() * 2, 0);
        }
    }

    /// One read into the free part of the buffer: spinning until `spin_until`, then asleep in
    /// the kernel until `deadline`. 0 at the end of the stream.
    fn read_some(&mut self, spin_until: Instant, deadline: Option<Instant>) -> io::Result<usize> {
        loop {
            match self.stream.read(&mut self.buf[self.end..]) {
                Ok(n) => return Ok(n),
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    let now = Instant::now();
                    if deadline.is_some_and(|d| now >= d) {
                        return Err(ErrorKind::TimedOut.into());
                    }
                    if now < spin_until {
                        std::thread::yield_now();
                    } else {
                        return self.read_asleep(now, deadline);
                    }
                }
                Err(e) => return Err(e),
            }
        }
    }

    /// A blocking read with the time left to `deadline` as its timeout.
    fn read_asleep(&mut self, now: Instant, deadline: Option<Instant>) -> io::Result<usize> {
        self.stream.set_nonblocking(false)?;
        let left = deadline.map(|d| d.saturating_duration_since(now).max(Duration::from_micros(1)));
        let r = self.stream.set_read_timeout(left).and_then(|()| loop {
            match self.stream.read(&mut self.buf[self.end..]) {
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                other => break other,
            }
        });
        self.stream.set_nonblocking(true)?;
        match r {
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                Err(ErrorKind::TimedOut.into())
            }
            other => other,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cosim::fmu::isolated::wire::{Frame, Value};

    fn frame(values: &[f64]) -> Vec<u8> {
        let mut f = Frame::default();
        f.result(&Ok(Value::Reals(values.to_vec())));
        f.finish().to_vec()
    }

    #[test]
    fn frames_cross_whole_however_the_bytes_arrive() {
        let (a, b) = UnixStream::pair().expect("pair");
        let mut rx = Channel::new(b).expect("channel");
        let mut tx = a;
        // Two frames, the first sent in three pieces with pauses longer than the spin, the
        // second in the same write as the first's tail; then a frame larger than the buffer.
        let one = frame(&[1.0, 2.0]);
        let two = frame(&[3.0]);
        let big = frame(&vec![0.5; 20_000]);
        let writer = std::thread::spawn(move || {
            tx.write_all(&one[..3]).unwrap();
            std::thread::sleep(Duration::from_millis(5));
            tx.write_all(&one[3..10]).unwrap();
            std::thread::sleep(Duration::from_millis(5));
            let mut rest = one[10..].to_vec();
            rest.extend_from_slice(&two);
            tx.write_all(&rest).unwrap();
            tx.write_all(&big).unwrap();
        });
        let mut body = Vec::new();
        let deadline = Some(Instant::now() + Duration::from_secs(10));
        for want in [frame(&[1.0, 2.0]), frame(&[3.0]), frame(&vec![0.5; 20_000])] {
            assert!(rx.recv(&mut body, deadline).expect("recv"));
            assert_eq!(body, want[4..]);
        }
        writer.join().unwrap();
        // The writer is gone: a clean end of the stream.
        assert!(!rx.recv(&mut body, deadline).expect("end"));
    }

    #[test]
    fn a_silent_peer_times_out_and_a_half_frame_is_an_error() {
        let (a, b) = UnixStream::pair().expect("pair");
        let mut rx = Channel::new(b).expect("channel");
        let mut body = Vec::new();
        let t0 = Instant::now();
        let e = rx.recv(&mut body, Some(t0 + Duration::from_millis(20))).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::TimedOut);
        let mut tx = a;
        tx.write_all(&frame(&[1.0])[..7]).unwrap();
        drop(tx);
        let e = rx
            .recv(&mut body, Some(Instant::now() + Duration::from_secs(5)))
            .unwrap_err();
        assert_eq!(e.kind(), ErrorKind::UnexpectedEof);
    }
}
