//! Byte transports behind one seam: real serial ports (8N1 at any baud, through `serialport`
//! without libudev), pseudo-terminal pairs, and in-memory pipes for unit tests. [`LineLink`]
//! turns a transport into a stream of lines with deadlines.

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::time::{Duration, Instant};

use serialport::{DataBits, FlowControl, Parity, SerialPort, StopBits, TTYPort};

use super::codec::{Line, LineFramer};

/// The default line speed (DESIGN §9).
pub const DEFAULT_BAUD: u32 = 115_200;

/// How long a write may wait for room in the port's output queue.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(2);

/// The longest line either side accepts; longer ones are dropped and counted as bad frames.
pub const MAX_LINE: usize = 512;

/// A byte stream with a read timeout: a read that times out returns `ErrorKind::TimedOut`
/// (or `WouldBlock`); end of stream or a hung-up port is an error or a zero-length read.
pub trait Transport: Read + Write + Send {
    fn set_read_timeout(&mut self, timeout: Duration) -> io::Result<()>;
    /// Throws away bytes received but not read yet (a host does this before its `HELLO`, so
    /// that frames queued for a previous host are not taken for answers).
    fn discard_input(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Transport for TTYPort {
    fn set_read_timeout(&mut self, timeout: Duration) -> io::Result<()> {
        SerialPort::set_timeout(self, timeout).map_err(io::Error::from)
    }
    fn discard_input(&mut self) -> io::Result<()> {
        SerialPort::clear(self, serialport::ClearBuffer::Input).map_err(io::Error::from)
    }
}

impl Transport for Box<dyn SerialPort> {
    fn set_read_timeout(&mut self, timeout: Duration) -> io::Result<()> {
        self.set_timeout(timeout).map_err(io::Error::from)
    }
    fn discard_input(&mut self) -> io::Result<()> {
        self.clear(serialport::ClearBuffer::Input).map_err(io::Error::from)
    }
}

/// A serial port that could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum PortError {
    #[error("{path}: cannot open serial port at {baud} baud: {source}")]
    Open { path: String, baud: u32, source: serialport::Error },
    #[error("cannot create a pseudo-terminal pair: {0}")]
    Pty(serialport::Error),
}

/// Opens a serial port (or a pseudo-terminal's slave side) 8N1, no flow control.
pub fn open(path: &str, baud: u32) -> Result<TTYPort, PortError> {
    serialport::new(path, baud)
        .data_bits(DataBits::Eight)
        .parity(Parity::None)
        .stop_bits(StopBits::One)
        .flow_control(FlowControl::None)
        .timeout(Duration::from_millis(100))
        .open_native()
        .map_err(|source| PortError::Open { path: path.to_string(), baud, source })
}

/// A pseudo-terminal pair: `(master, slave)`; the slave's path is `slave.name()`. The side that
/// emulates a device keeps both: holding the slave open keeps the master readable while no
/// host has the port open.
pub fn pty_pair() -> Result<(TTYPort, TTYPort), PortError> {
    TTYPort::pair().map_err(PortError::Pty)
}

/// The path a host opens to reach `port` (a pseudo-terminal's slave side: `/dev/pts/N`).
pub fn port_path(port: &TTYPort) -> String {
    serialport::SerialPort::name(port).unwrap_or_default()
}

/// One end of an in-memory byte pipe (tests).
pub struct MemPipe {
    rx: Receiver<Vec<u8>>,
    tx: Sender<Vec<u8>>,
    pending: VecDeque<u8>,
    timeout: Duration,
}

/// Two connected in-memory ends.
pub fn mem_pair() -> (MemPipe, MemPipe) {
    let (a_tx, b_rx) = channel();
    let (b_tx, a_rx) = channel();
    let end = |rx, tx| MemPipe { rx, tx, pending: VecDeque::new(), timeout: Duration::from_millis(100) };
    (end(a_rx, a_tx), end(b_rx, b_tx))
}

impl Read for MemPipe {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if self.pending.is_empty() {
            match self.rx.recv_timeout(self.timeout) {
                Ok(bytes) => self.pending.extend(bytes),
                Err(RecvTimeoutError::Timeout) => return Err(io::ErrorKind::TimedOut.into()),
                Err(RecvTimeoutError::Disconnected) => return Ok(0),
            }
        }
        let n = buf.len().min(self.pending.len());
        for (slot, b) in buf.iter_mut().zip(self.pending.drain(..n)) {
            *slot = b;
        }
        Ok(n)
    }
}

impl Write for MemPipe {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.tx.send(buf.to_vec()).map_err(|_| io::Error::from(io::ErrorKind::BrokenPipe))?;
        Ok(buf.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Transport for MemPipe {
    fn set_read_timeout(&mut self, timeout: Duration) -> io::Result<()> {
        self.timeout = timeout;
        Ok(())
    }
    fn discard_input(&mut self) -> io::Result<()> {
        self.pending.clear();
        while self.rx.try_recv().is_ok() {}
        Ok(())
    }
}

/// What a read produced.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Received {
    Line(Line),
    /// The deadline passed first.
    Timeout,
}

/// Lines over a transport, with byte counters.
pub struct LineLink<T: Transport> {
    port: T,
    framer: LineFramer,
    lines: VecDeque<Line>,
    buf: [u8; 256],
    timeout: Option<Duration>,
    /// Busy-poll the port instead of sleeping in the kernel until data comes (see
    /// [`LineLink::set_spin`]).
    spin: bool,
    write_timeout: Duration,
    /// Bytes read and written so far.
    pub bytes_in: u64,
    pub bytes_out: u64,
}

/// Whether an I/O error means the other side is gone (as opposed to a timeout).
pub fn is_closed(e: &io::Error) -> bool {
    !matches!(e.kind(), io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted)
}

impl<T: Transport> LineLink<T> {
    pub fn new(port: T) -> Self {
        LineLink {
            port,
            framer: LineFramer::new(MAX_LINE),
            lines: VecDeque::new(),
            buf: [0; 256],
            timeout: None,
            spin: false,
            write_timeout: WRITE_TIMEOUT,
            bytes_in: 0,
            bytes_out: 0,
        }
    }

    /// The next line, or [`Received::Timeout`] once `deadline` has passed and a last look at
    /// the port found none. An error means the port is gone (a zero-length read is reported as
    /// `UnexpectedEof`).
    pub fn next_line(&mut self, deadline: Instant) -> io::Result<Received> {
        self.next_line_idle(deadline, None)
    }

    /// [`LineLink::next_line`] that, while nothing has come, calls `idle.1` at least every
    /// `idle.0` (reads wait no longer than that): the host keeps its working set warm there.
    pub fn next_line_idle(
        &mut self,
        deadline: Instant,
        mut idle: Option<(Duration, &mut dyn FnMut())>,
    ) -> io::Result<Received> {
        let mut next_idle = Instant::now();
        let mut last_look = false;
        loop {
            if let Some((every, f)) = idle.as_mut()
                && self.lines.is_empty()
                && Instant::now() >= next_idle
            {
                f();
                next_idle = Instant::now() + *every;
            }
            if let Some(line) = self.lines.pop_front() {
                return Ok(Received::Line(line));
            }
            if last_look {
                return Ok(Received::Timeout);
            }
            let now = Instant::now();
            // Past the deadline, one more read that does not wait: a process held up past its
            // deadline (descheduled on a loaded machine) must not call the other side silent
            // while its lines wait in the port.
            last_look = now >= deadline;
            // Wake at least every 100 ms, never later than the deadline.
            let longest = idle.as_ref().map_or(Duration::from_millis(100), |(every, _)| *every);
            let wait = if self.spin || last_look {
                Duration::ZERO
            } else {
                (deadline - now).min(longest).max(Duration::from_micros(50))
            };
            if self.timeout != Some(wait) {
                self.port.set_read_timeout(wait)?;
                self.timeout = Some(wait);
            }
            match self.port.read(&mut self.buf) {
                Ok(0) => return Err(io::Error::new(io::ErrorKind::UnexpectedEof, "the other side closed the port")),
                Ok(n) => {
                    self.bytes_in += n as u64;
                    self.framer.push_into(&self.buf[..n], &mut self.lines);
                }
                Err(e) if !is_closed(&e) => {}
                Err(e) => return Err(e),
            }
        }
    }

    /// Busy-polling: a read returns at once when nothing has arrived, and the caller polls
    /// again. One core stays at 100 %, but the thread is on it, caches warm, when a frame
    /// lands: the lowest and steadiest latency (as a real-time host would run).
    pub fn set_spin(&mut self, spin: bool) {
        self.spin = spin;
    }

    /// How long a write may wait for room in the output queue (default [`WRITE_TIMEOUT`]); then
    /// it fails with `ErrorKind::TimedOut`, and what it had not written is lost.
    pub fn set_write_timeout(&mut self, timeout: Duration) {
        self.write_timeout = timeout;
    }

    /// Writes one encoded frame (its newline included).
    pub fn send(&mut self, line: &str) -> io::Result<()> {
        self.send_bytes(line.as_bytes())
    }

    /// Writes raw bytes (fault injection writes altered frames). The port's timeout is the
    /// read deadline's, so a write that finds the output queue full waits in short steps, up
    /// to [`WRITE_TIMEOUT`] in all, before it counts as the port being gone.
    pub fn send_bytes(&mut self, bytes: &[u8]) -> io::Result<()> {
        let give_up = Instant::now() + self.write_timeout;
        let mut rest = bytes;
        while !rest.is_empty() {
            match self.port.write(rest) {
                Ok(0) => return Err(io::Error::new(io::ErrorKind::WriteZero, "the port accepts no more bytes")),
                Ok(n) => rest = &rest[n..],
                Err(e) if !is_closed(&e) && Instant::now() < give_up => {}
                Err(e) if !is_closed(&e) => {
                    return Err(io::Error::new(
                        io::ErrorKind::TimedOut,
                        format!("nobody read the port for {} s", self.write_timeout.as_secs_f64()),
                    ));
                }
                Err(e) => return Err(e),
            }
        }
        self.bytes_out += bytes.len() as u64;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::codec::HostFrame;

    #[test]
    fn lines_cross_an_in_memory_pipe_with_deadlines() {
        let (a, b) = mem_pair();
        let (mut a, mut b) = (LineLink::new(a), LineLink::new(b));
        let stop = HostFrame::Stop.encode();
        let (first, rest) = stop.as_bytes().split_at(2);
        a.send_bytes(first).unwrap();
        a.send_bytes(rest).unwrap();
        let got = b.next_line(Instant::now() + Duration::from_secs(1)).unwrap();
        assert_eq!(got, Received::Line(Line::Text(stop.trim_end().to_string())));
        let t0 = Instant::now();
        assert_eq!(b.next_line(t0 + Duration::from_millis(30)).unwrap(), Received::Timeout);
        assert!(t0.elapsed() >= Duration::from_millis(30));
        drop(a);
        assert!(b.next_line(Instant::now() + Duration::from_secs(1)).is_err());
    }

    /// A robot whose host died must not wait for it: once the pseudo-terminal's queue is full,
    /// a write gives up after the write timeout with `TimedOut` (the robot counts the frame as
    /// unread and goes on), and the bytes it had not written are not counted as sent.
    #[test]
    fn a_write_nobody_reads_times_out_and_is_not_counted() {
        let (master, _slave) = pty_pair().unwrap();
        let mut robot = LineLink::new(master);
        robot.set_write_timeout(Duration::from_millis(10));
        let frame = format!("S 1 5 {}*00\n", "0.123456789 ".repeat(7).trim_end());
        let mut sent = 0u64;
        let error = loop {
            let t0 = Instant::now();
            match robot.send(&frame) {
                Ok(()) => sent += 1,
                Err(e) => break (e, t0.elapsed()),
            }
            // A pseudo-terminal holds some 64 KiB; far beyond that the test has failed.
            assert!(sent < 100_000, "{sent} frames went into a queue nobody reads");
        };
        assert_eq!(error.0.kind(), io::ErrorKind::TimedOut, "{}", error.0);
        assert!(error.1 >= Duration::from_millis(10), "gave up after {:?}", error.1);
        assert!(sent > 10, "the queue took only {sent} frames");
        assert_eq!(robot.bytes_out, sent * frame.len() as u64);
    }

    /// A host held up past its deadline (descheduled on a loaded machine) called a robot silent
    /// whose line had been waiting in the port all along: it gave up without looking.
    #[test]
    fn a_line_waiting_when_the_deadline_has_passed_is_read_not_a_timeout() {
        let (master, slave) = pty_pair().unwrap();
        let host = open(&slave.name().unwrap(), DEFAULT_BAUD).unwrap();
        let (mut robot, mut host) = (LineLink::new(master), LineLink::new(host));
        for spin in [false, true] {
            host.set_spin(spin);
            let deadline = Instant::now();
            robot.send("S 1 5 0.1*00\n").unwrap();
            std::thread::sleep(Duration::from_millis(30));
            let got = host.next_line(deadline).unwrap();
            assert_eq!(got, Received::Line(Line::Text("S 1 5 0.1*00".into())), "spin {spin}");
            assert_eq!(host.next_line(Instant::now()).unwrap(), Received::Timeout, "spin {spin}: nothing else came");
        }
        let (a, b) = mem_pair();
        let (mut a, mut b) = (LineLink::new(a), LineLink::new(b));
        let deadline = Instant::now();
        a.send("S 2 5 0.1*00\n").unwrap();
        assert_eq!(b.next_line(deadline).unwrap(), Received::Line(Line::Text("S 2 5 0.1*00".into())));
    }

    #[test]
    fn lines_cross_a_pseudo_terminal() {
        let (master, _slave) = pty_pair().unwrap();
        let path = _slave.name().unwrap();
        let host = open(&path, DEFAULT_BAUD).unwrap();
        let (mut robot, mut host) = (LineLink::new(master), LineLink::new(host));
        host.send(&HostFrame::Stop.encode()).unwrap();
        let got = robot.next_line(Instant::now() + Duration::from_secs(2)).unwrap();
        assert_eq!(got, Received::Line(Line::Text(HostFrame::Stop.encode().trim_end().to_string())));
        robot.send("S 1 5 0.1*00\n").unwrap();
        let got = host.next_line(Instant::now() + Duration::from_secs(2)).unwrap();
        assert_eq!(got, Received::Line(Line::Text("S 1 5 0.1*00".into())));
    }
}
