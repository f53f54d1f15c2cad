//! The serial protocol as a pure codec (DESIGN §9): no I/O here.
//!
//! One frame per line, ASCII, fields separated by one space, numbers as decimal text, each line
//! ending `*HH\n` with HH the XOR of the bytes before `*` in upper-case hex (like NMEA).
//!
//! Robot → host: `HELLO name version n_sensors n_actuators period_ms`, `S seq t_ms y1 … yn`,
//! `ERR code text`, and from a robot that runs its controller on board `A seq u kp kd ki` (what
//! it applied at sample `seq`, with the gains it used). Host → robot: `HELLO qfi version`, `U seq u1 … um`, `K seq kp kd ki`,
//! `STOP`, `RESET [key=value …]`. [`LineFramer`] cuts a byte stream into lines across partial
//! reads and drops overlong lines.

use std::fmt::Write as _;

/// A frame the robot sends.
#[derive(Debug, Clone, PartialEq)]
pub enum RobotFrame {
    Hello {
        name: String,
        version: String,
        sensors: usize,
        actuators: usize,
        period_ms: u32,
    },
    Sensors {
        seq: u32,
        t_ms: u64,
        y: Vec<f64>,
    },
    /// From a robot with its controller on board, after sample `seq`'s `S`: the force applied
    /// and the gains the controller used.
    Applied {
        seq: u32,
        u: f64,
        kp: f64,
        kd: f64,
        ki: f64,
    },
    Error {
        code: u32,
        text: String,
    },
}

/// A frame the host sends.
#[derive(Debug, Clone, PartialEq)]
pub enum HostFrame {
    Hello { version: String },
    Command { seq: u32, u: Vec<f64> },
    Gains { seq: u32, kp: f64, kd: f64, ki: f64 },
    Stop,
    Reset { params: Vec<(String, String)> },
}

/// Why a line is not a frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FrameError {
    NotAscii,
    MissingChecksum,
    BadChecksum { expected: u8, found: String },
    Empty,
    UnknownKind(String),
    Field { kind: &'static str, what: String },
}

impl std::fmt::Display for FrameError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FrameError::NotAscii => f.write_str("line is not printable ASCII"),
            FrameError::MissingChecksum => f.write_str("line has no `*HH` checksum"),
            FrameError::BadChecksum { expected, found } => {
                write!(f, "checksum `{found}` does not match {expected:02X}")
            }
            FrameError::Empty => f.write_str("empty frame"),
            FrameError::UnknownKind(k) => write!(f, "unknown frame kind `{k}`"),
            FrameError::Field { kind, what } => write!(f, "{kind} frame: {what}"),
        }
    }
}

impl std::error::Error for FrameError {}

/// XOR of the bytes.
pub fn checksum(body: &[u8]) -> u8 {
    body.iter().fold(0, |a, b| a ^ b)
}

/// `body*HH\n`.
pub fn seal(body: &str) -> String {
    format!("{body}*{:02X}\n", checksum(body.as_bytes()))
}

/// The body of a line (`\r`/`\n` already removed) after checking its checksum.
pub fn open(line: &str) -> Result<&str, FrameError> {
    if !line.bytes().all(|b| (0x20..0x7f).contains(&b)) {
        return Err(FrameError::NotAscii);
    }
    let (body, hh) = line.rsplit_once('*').ok_or(FrameError::MissingChecksum)?;
    let expected = checksum(body.as_bytes());
    match u8::from_str_radix(hh, 16) {
        Ok(v)
            if hh.len() == 2
                && hh.bytes().all(|b| b.is_ascii_digit() || (b'A'..=b'F').contains(&b))
                && v == expected =>
        {
            Ok(body)
        }
        _ => Err(FrameError::BadChecksum { expected, found: hh.to_string() }),
    }
}

/// A number as the link writes it: the shortest text that reads back to the same bits, in
/// exponent form for very small or large magnitudes (so that a line stays short: plain
/// decimal `f64::MIN_POSITIVE` alone has 300 digits). Non-finite values are sent as 0.
pub fn number(x: f64) -> String {
    let mut s = String::new();
    push_number(&mut s, x);
    s
}

/// Appends [`number`]`(x)` to `out`.
pub fn push_number(out: &mut String, x: f64) {
    let _ = if !x.is_finite() {
        write!(out, "0")
    } else if x != 0.0 && !(1e-5..1e16).contains(&x.abs()) {
        write!(out, "{x:e}")
    } else {
        write!(out, "{x}")
    };
}

fn parse_f64(kind: &'static str, s: &str) -> Result<f64, FrameError> {
    let ok = !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit() || matches!(b, b'-' | b'+' | b'.' | b'e' | b'E'));
    match s.parse::<f64>() {
        Ok(v) if ok && v.is_finite() => Ok(v),
        _ => Err(FrameError::Field { kind, what: format!("expected a finite number, found `{s}`") }),
    }
}

fn parse_int<T: std::str::FromStr>(kind: &'static str, name: &str, s: &str) -> Result<T, FrameError> {
    s.parse::<T>()
        .map_err(|_| FrameError::Field { kind, what: format!("{name}: expected a whole number, found `{s}`") })
}

fn numbers(values: &[f64]) -> String {
    let mut s = String::new();
    for v in values {
        s.push(' ');
        push_number(&mut s, *v);
    }
    s
}

/// `U seq u…` into `out` (cleared first), without building a [`HostFrame`].
pub fn command_into(out: &mut String, seq: u32, u: &[f64]) {
    out.clear();
    let _ = write!(out, "U {seq}");
    for v in u {
        out.push(' ');
        push_number(out, *v);
    }
    seal_in_place(out);
}

/// `K seq kp kd ki` into `out` (cleared first).
pub fn gains_into(out: &mut String, seq: u32, kp: f64, kd: f64, ki: f64) {
    out.clear();
    let _ = write!(out, "K {seq}");
    for v in [kp, kd, ki] {
        out.push(' ');
        push_number(out, v);
    }
    seal_in_place(out);
}

/// Appends `*HH\n` to a frame body in `out`.
fn seal_in_place(out: &mut String) {
    let c = checksum(out.as_bytes());
    let _ = writeln!(out, "*{c:02X}");
}

impl RobotFrame {
    /// The line, checksum and newline included.
    pub fn encode(&self) -> String {
        seal(&match self {
            RobotFrame::Hello { name, version, sensors, actuators, period_ms } => {
                format!("HELLO {name} {version} {sensors} {actuators} {period_ms}")
            }
            RobotFrame::Sensors { seq, t_ms, y } => format!("S {seq} {t_ms}{}", numbers(y)),
            RobotFrame::Applied { seq, u, kp, kd, ki } => format!("A {seq}{}", numbers(&[*u, *kp, *kd, *ki])),
            RobotFrame::Error { code, text } => format!("ERR {code} {}", text.replace(['*', '\n', '\r'], " ")),
        })
    }

    /// Parses a line (without its line ending).
    pub fn decode(line: &str) -> Result<RobotFrame, FrameError> {
        let body = open(line)?;
        let f: Vec<&str> = body.split(' ').collect();
        match f.first().copied() {
            None | Some("") => Err(FrameError::Empty),
            Some("HELLO") => match f.as_slice() {
                [_, name, version, s, a, p] => Ok(RobotFrame::Hello {
                    name: name.to_string(),
                    version: version.to_string(),
                    sensors: parse_int("HELLO", "n_sensors", s)?,
                    actuators: parse_int("HELLO", "n_actuators", a)?,
                    period_ms: parse_int("HELLO", "period_ms", p)?,
                }),
                _ => {
                    Err(FrameError::Field { kind: "HELLO", what: format!("expected 5 fields, found {}", f.len() - 1) })
                }
            },
            Some("S") => {
                if f.len() < 3 {
                    return Err(FrameError::Field { kind: "S", what: "expected seq t_ms y1 …".into() });
                }
                Ok(RobotFrame::Sensors {
                    seq: parse_int("S", "seq", f[1])?,
                    t_ms: parse_int("S", "t_ms", f[2])?,
                    y: f[3..].iter().map(|v| parse_f64("S", v)).collect::<Result<_, _>>()?,
                })
            }
            Some("A") => match f.as_slice() {
                [_, seq, u, kp, kd, ki] => Ok(RobotFrame::Applied {
                    seq: parse_int("A", "seq", seq)?,
                    u: parse_f64("A", u)?,
                    kp: parse_f64("A", kp)?,
                    kd: parse_f64("A", kd)?,
                    ki: parse_f64("A", ki)?,
                }),
                _ => Err(FrameError::Field { kind: "A", what: "expected seq u kp kd ki".into() }),
            },
            Some("ERR") => {
                if f.len() < 2 {
                    return Err(FrameError::Field { kind: "ERR", what: "expected code text".into() });
                }
                Ok(RobotFrame::Error { code: parse_int("ERR", "code", f[1])?, text: f[2..].join(" ") })
            }
            Some(k) => Err(FrameError::UnknownKind(k.to_string())),
        }
    }
}

impl HostFrame {
    /// The line, checksum and newline included.
    pub fn encode(&self) -> String {
        let mut out = String::with_capacity(64);
        self.encode_into(&mut out);
        out
    }

    /// [`HostFrame::encode`] into a reused buffer (cleared first): the control loop's path.
    pub fn encode_into(&self, out: &mut String) {
        out.clear();
        match self {
            HostFrame::Command { seq, u } => return command_into(out, *seq, u),
            HostFrame::Gains { seq, kp, kd, ki } => return gains_into(out, *seq, *kp, *kd, *ki),
            HostFrame::Hello { version } => {
                let _ = write!(out, "HELLO qfi {version}");
            }
            HostFrame::Stop => out.push_str("STOP"),
            HostFrame::Reset { params } => {
                out.push_str("RESET");
                for (k, v) in params {
                    let _ = write!(out, " {k}={v}");
                }
            }
        }
        seal_in_place(out);
    }

    /// Parses a line (without its line ending).
    pub fn decode(line: &str) -> Result<HostFrame, FrameError> {
        let body = open(line)?;
        let f: Vec<&str> = body.split(' ').collect();
        match f.first().copied() {
            None | Some("") => Err(FrameError::Empty),
            Some("HELLO") => match f.as_slice() {
                [_, "qfi", version] => Ok(HostFrame::Hello { version: version.to_string() }),
                _ => Err(FrameError::Field { kind: "HELLO", what: "expected `HELLO qfi VERSION`".into() }),
            },
            Some("U") => {
                if f.len() < 2 {
                    return Err(FrameError::Field { kind: "U", what: "expected seq u1 …".into() });
                }
                Ok(HostFrame::Command {
                    seq: parse_int("U", "seq", f[1])?,
                    u: f[2..].iter().map(|v| parse_f64("U", v)).collect::<Result<_, _>>()?,
                })
            }
            Some("K") => match f.as_slice() {
                [_, seq, kp, kd, ki] => Ok(HostFrame::Gains {
                    seq: parse_int("K", "seq", seq)?,
                    kp: parse_f64("K", kp)?,
                    kd: parse_f64("K", kd)?,
                    ki: parse_f64("K", ki)?,
                }),
                _ => Err(FrameError::Field { kind: "K", what: "expected seq kp kd ki".into() }),
            },
            Some("STOP") if f.len() == 1 => Ok(HostFrame::Stop),
            Some("RESET") => {
                let mut params = Vec::new();
                for kv in &f[1..] {
                    let (k, v) = kv.split_once('=').ok_or_else(|| FrameError::Field {
                        kind: "RESET",
                        what: format!("expected key=value, found `{kv}`"),
                    })?;
                    params.push((k.to_string(), v.to_string()));
                }
                Ok(HostFrame::Reset { params })
            }
            Some(k) => Err(FrameError::UnknownKind(k.to_string())),
        }
    }
}

/// What the framer produced.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Line {
    /// A complete line (without `\r\n`).
    Text(String),
    /// A line longer than the limit was dropped (its bytes up to the next newline).
    Overlong,
}

/// Cuts a byte stream into lines across arbitrary partial reads.
#[derive(Debug, Clone)]
pub struct LineFramer {
    buf: Vec<u8>,
    max: usize,
    skipping: bool,
}

impl LineFramer {
    /// Lines longer than `max` bytes are dropped.
    pub fn new(max: usize) -> Self {
        LineFramer { buf: Vec::with_capacity(max.min(4096)), max, skipping: false }
    }

    /// Feeds bytes; returns the lines they complete.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<Line> {
        let mut out = std::collections::VecDeque::new();
        self.push_into(bytes, &mut out);
        out.into()
    }

    /// Feeds bytes; appends the lines they complete to `out`.
    pub fn push_into(&mut self, bytes: &[u8], out: &mut std::collections::VecDeque<Line>) {
        for &b in bytes {
            if b == b'\n' {
                if self.skipping {
                    self.skipping = false;
                    out.push_back(Line::Overlong);
                } else {
                    if self.buf.last() == Some(&b'\r') {
                        self.buf.pop();
                    }
                    out.push_back(Line::Text(String::from_utf8_lossy(&self.buf).into_owned()));
                }
                self.buf.clear();
            } else if !self.skipping {
                if self.buf.len() >= self.max {
                    self.skipping = true;
                    self.buf.clear();
                } else {
                    self.buf.push(b);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_round_trip() {
        let robot = [
            RobotFrame::Hello {
                name: "cartpole".into(),
                version: "1.0".into(),
                sensors: 4,
                actuators: 1,
                period_ms: 5,
            },
            RobotFrame::Sensors { seq: 7, t_ms: 35, y: vec![0.17453292519943295, -0.1, 0.0, 2.5e-7] },
            RobotFrame::Applied { seq: 7, u: -4.999999999999999, kp: 81.25, kd: 1e-9, ki: 0.0 },
            RobotFrame::Error { code: 3, text: "watchdog fired".into() },
        ];
        // An A frame has exactly its five fields.
        assert!(RobotFrame::decode(seal("A 7 1 2 3").trim_end()).is_err());
        assert!(RobotFrame::decode(seal("A 7 1 2 3 4 5").trim_end()).is_err());
        for f in robot {
            let line = f.encode();
            assert!(line.ends_with('\n'));
            assert_eq!(RobotFrame::decode(line.trim_end()).unwrap(), f);
        }
        let host = [
            HostFrame::Hello { version: "0.1.0".into() },
            HostFrame::Command { seq: 9, u: vec![-4.999999, 0.0] },
            HostFrame::Gains { seq: 10, kp: 100.0, kd: 10.5, ki: 0.25 },
            HostFrame::Stop,
            HostFrame::Reset { params: vec![("theta0_deg".into(), "5".into())] },
        ];
        for f in host {
            assert_eq!(HostFrame::decode(f.encode().trim_end()).unwrap(), f);
        }
    }

    #[test]
    fn checksums_are_nmea_style() {
        // XOR of "STOP" = 0x53 ^ 0x54 ^ 0x4F ^ 0x50.
        assert_eq!(HostFrame::Stop.encode(), format!("STOP*{:02X}\n", 0x53 ^ 0x54 ^ 0x4F ^ 0x50));
        assert!(matches!(HostFrame::decode("STOP*00"), Err(FrameError::BadChecksum { .. })));
        assert_eq!(HostFrame::decode("STOP"), Err(FrameError::MissingChecksum));
        let good = HostFrame::Gains { seq: 1, kp: 1.0, kd: 2.0, ki: 3.0 }.encode();
        // Any one flipped character is caught.
        for i in 0..good.len() - 4 {
            let mut b = good.trim_end().as_bytes().to_vec();
            b[i] ^= 0x01;
            let s = String::from_utf8_lossy(&b).into_owned();
            assert!(HostFrame::decode(&s).is_err(), "corruption at {i} not caught: {s}");
        }
    }

    #[test]
    fn bad_fields_are_rejected() {
        let robot = |l: &str| RobotFrame::decode(l.trim_end()).unwrap_err().to_string();
        let host = |l: &str| HostFrame::decode(l.trim_end()).unwrap_err().to_string();
        assert!(robot(&seal("S 1 2 nan")).contains("finite number"));
        assert!(robot(&seal("S x 2 0.1")).contains("seq"));
        assert!(robot(&seal("Q 1")).contains("unknown frame kind"));
        assert!(robot(&seal("HELLO robot 1 four 1 5")).contains("n_sensors"));
        assert!(host(&seal("K 1 2 3")).contains("seq kp kd ki"));
        assert!(host(&seal("U 1 inf")).contains("finite number"));
        assert!(host(&seal("RESET theta0")).contains("key=value"));
        assert!(host(&seal("HELLO robot 1")).contains("HELLO qfi VERSION"));
    }

    #[test]
    fn the_framer_handles_partial_reads_and_overlong_lines() {
        let stream = format!("{}{}", HostFrame::Stop.encode(), HostFrame::Command { seq: 1, u: vec![1.5] }.encode());
        let mut f = LineFramer::new(64);
        let mut lines = Vec::new();
        for chunk in stream.as_bytes().chunks(3) {
            lines.extend(f.push(chunk));
        }
        assert_eq!(lines.len(), 2);
        assert!(matches!(&lines[1], Line::Text(t) if HostFrame::decode(t).is_ok()));
        let mut f = LineFramer::new(8);
        let out = f.push(b"0123456789abcdef\nSTOP*07\r\n");
        assert_eq!(out, vec![Line::Overlong, Line::Text("STOP*07".into())]);
    }
}
