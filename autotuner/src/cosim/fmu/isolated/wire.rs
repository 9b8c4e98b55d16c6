//! The wire format between the tuner and a plant worker: length-prefixed binary frames,
//! little-endian, `f64` as its bits (the values cross exactly, so an isolated plant flies the
//! same numbers as an in-process one).
//!
//! - A **request** is a batch of calls: `[u32 body length][u16 call count][call]...`, each call
//!   an op code and its arguments. The calls that return nothing (sets, reset, initialisation,
//!   do step) are queued by the tuner and sent with the next call that returns values, so a
//!   controller period (set `thrust_cmd`, do step, get `z`, `vz`, `az`) is one round trip.
//! - A **reply** has one result per call, in order, up to the first that failed:
//!   `[u32 body length][u16 result count][result]...`; a result is `0` and the call's values
//!   (reals: `[u16 n][f64]...`; boolean: `[u8]`; else nothing) or `1` and `[u32 n][UTF-8
//!   message]`. The worker stops a batch at its first failure, as the in-process loop stops at
//!   the call that failed.
//! - Right after it starts, the worker sends one reply with one result: ready, or why not.

/// The largest frame either side accepts \[bytes\]: far above any batch the loop sends (a
/// run's start values are a few hundred bytes), far below what a garbled length would ask for.
pub(super) const MAX_FRAME: usize = 1 << 20;

/// A call's op code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub(super) enum Code {
    SetReal = 1,
    SetInt = 2,
    SetBool = 3,
    SetReals = 4,
    GetReals = 5,
    GetBool = 6,
    Reset = 7,
    Initialize = 8,
    DoStep = 9,
}

impl Code {
    fn from_u8(b: u8) -> Option<Self> {
        use Code::*;
        Some(match b {
            1 => SetReal,
            2 => SetInt,
            3 => SetBool,
            4 => SetReals,
            5 => GetReals,
            6 => GetBool,
            7 => Reset,
            8 => Initialize,
            9 => DoStep,
            _ => return None,
        })
    }
}

/// One call, as the worker decodes it (borrowing the request's bytes).
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Call<'a> {
    SetReal {
        vr: u32,
        name: &'a str,
        value: f64,
    },
    SetInt {
        vr: u32,
        name: &'a str,
        enumeration: bool,
        value: i32,
    },
    SetBool {
        vr: u32,
        name: &'a str,
        value: bool,
    },
    SetReals {
        vrs: Vec<u32>,
        values: Vec<f64>,
    },
    GetReals {
        vrs: Vec<u32>,
    },
    GetBool {
        vr: u32,
        name: &'a str,
    },
    Reset,
    Initialize {
        stop: Option<f64>,
    },
    DoStep {
        t: f64,
        h: f64,
    },
}

/// What a successful call returns.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Value {
    None,
    Reals(Vec<f64>),
    Bool(bool),
}

/// A frame being built: a request or a reply. The first 6 bytes are the header, written by
/// [`Frame::finish`].
#[derive(Debug)]
pub(super) struct Frame {
    buf: Vec<u8>,
    count: u16,
}

impl Default for Frame {
    fn default() -> Self {
        Frame {
            buf: vec![0; 6],
            count: 0,
        }
    }
}

impl Frame {
    /// Empties the frame for the next batch (keeping its allocation).
    pub(super) fn clear(&mut self) {
        self.buf.truncate(6);
        self.count = 0;
    }

    fn entry(&mut self, code: u8) {
        self.count += 1;
        self.buf.push(code);
    }

    fn name(&mut self, name: &str) {
        let n = u8::try_from(name.len()).unwrap_or(u8::MAX);
        self.buf.push(n);
        self.buf.extend_from_slice(&name.as_bytes()[..usize::from(n)]);
    }

    fn u32(&mut self, x: u32) {
        self.buf.extend_from_slice(&x.to_le_bytes());
    }

    fn f64(&mut self, x: f64) {
        self.buf.extend_from_slice(&x.to_le_bytes());
    }

    fn vrs(&mut self, vrs: &[u32]) {
        self.buf.extend_from_slice(&(vrs.len() as u16).to_le_bytes());
        for &v in vrs {
            self.u32(v);
        }
    }

    /// Appends a call (`vrs` and `values` of at most `u16::MAX` entries: the loop's lists
    /// have at most 8).
    pub(super) fn call(&mut self, call: &Call<'_>) {
        match call {
            Call::SetReal { vr, name, value } => {
                self.entry(Code::SetReal as u8);
                self.u32(*vr);
                self.name(name);
                self.f64(*value);
            }
            Call::SetInt {
                vr,
                name,
                enumeration,
                value,
            } => {
                self.entry(Code::SetInt as u8);
                self.u32(*vr);
                self.name(name);
                self.buf.push(u8::from(*enumeration));
                self.buf.extend_from_slice(&value.to_le_bytes());
            }
            Call::SetBool { vr, name, value } => {
                self.entry(Code::SetBool as u8);
                self.u32(*vr);
                self.name(name);
                self.buf.push(u8::from(*value));
            }
            Call::SetReals { vrs, values } => {
                self.entry(Code::SetReals as u8);
                self.vrs(vrs);
                for &v in values {
                    self.f64(v);
                }
            }
            Call::GetReals { vrs } => {
                self.entry(Code::GetReals as u8);
                self.vrs(vrs);
            }
            Call::GetBool { vr, name } => {
                self.entry(Code::GetBool as u8);
                self.u32(*vr);
                self.name(name);
            }
            Call::Reset => self.entry(Code::Reset as u8),
            Call::Initialize { stop } => {
                self.entry(Code::Initialize as u8);
                self.buf.push(u8::from(stop.is_some()));
                self.f64(stop.unwrap_or(0.0));
            }
            Call::DoStep { t, h } => {
                self.entry(Code::DoStep as u8);
                self.f64(*t);
                self.f64(*h);
            }
        }
    }

    /// Appends a result.
    pub(super) fn result(&mut self, r: &Result<Value, String>) {
        match r {
            Ok(v) => {
                self.entry(0);
                match v {
                    Value::None => {}
                    Value::Reals(x) => {
                        self.buf.extend_from_slice(&(x.len() as u16).to_le_bytes());
                        for &v in x {
                            self.f64(v);
                        }
                    }
                    Value::Bool(b) => self.buf.push(u8::from(*b)),
                }
            }
            Err(m) => {
                self.entry(1);
                self.u32(m.len() as u32);
                self.buf.extend_from_slice(m.as_bytes());
            }
        }
    }

    /// The whole frame, header written.
    pub(super) fn finish(&mut self) -> &[u8] {
        let body = (self.buf.len() - 4) as u32;
        self.buf[..4].copy_from_slice(&body.to_le_bytes());
        self.buf[4..6].copy_from_slice(&self.count.to_le_bytes());
        &self.buf
    }
}

/// The length of the whole frame at the start of `buf` (length prefix included), once all of
/// it is there: `Ok(None)` while it is not; an error for a length outside [2, [`MAX_FRAME`]]
/// (refused before anything is allocated for it).
pub(super) fn whole_frame(buf: &[u8]) -> std::io::Result<Option<usize>> {
    let Some(head) = buf.get(..4) else { return Ok(None) };
    let n = u32::from_le_bytes([head[0], head[1], head[2], head[3]]) as usize;
    if !(2..=MAX_FRAME).contains(&n) {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("a frame of {n} bytes (allowed: 2 to {MAX_FRAME})"),
        ));
    }
    Ok((buf.len() >= 4 + n).then_some(4 + n))
}

/// A cursor over a frame's body; every read names what was cut short.
pub(super) struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    pub(super) fn new(bytes: &'a [u8]) -> Self {
        Cursor { bytes, at: 0 }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        match end {
            Some(e) => {
                let s = &self.bytes[self.at..e];
                self.at = e;
                Ok(s)
            }
            None => Err(format!(
                "the frame ends inside {what} (byte {} of {})",
                self.at,
                self.bytes.len()
            )),
        }
    }

    fn u8(&mut self, what: &str) -> Result<u8, String> {
        Ok(self.take(1, what)?[0])
    }

    fn u16(&mut self, what: &str) -> Result<u16, String> {
        let b = self.take(2, what)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }

    fn u32(&mut self, what: &str) -> Result<u32, String> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn f64(&mut self, what: &str) -> Result<f64, String> {
        let b = self.take(8, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_le_bytes(a))
    }

    fn name(&mut self) -> Result<&'a str, String> {
        let n = self.u8("a variable name")?;
        let b = self.take(usize::from(n), "a variable name")?;
        std::str::from_utf8(b).map_err(|_| "a variable name is not UTF-8".to_string())
    }

    fn vrs(&mut self) -> Result<Vec<u32>, String> {
        let n = self.u16("a value-reference count")?;
        (0..n).map(|_| self.u32("a value reference")).collect()
    }

    /// The entry count of the frame (its first two bytes).
    pub(super) fn count(&mut self) -> Result<usize, String> {
        Ok(usize::from(self.u16("the entry count")?))
    }

    /// Whether the whole body was read.
    pub(super) fn at_end(&self) -> bool {
        self.at == self.bytes.len()
    }

    /// The next call of a request.
    pub(super) fn call(&mut self) -> Result<Call<'a>, String> {
        let b = self.u8("an op code")?;
        let code = Code::from_u8(b).ok_or_else(|| format!("unknown op code {b}"))?;
        Ok(match code {
            Code::SetReal => Call::SetReal {
                vr: self.u32("set real")?,
                name: self.name()?,
                value: self.f64("set real")?,
            },
            Code::SetInt => {
                let vr = self.u32("set integer")?;
                let name = self.name()?;
                let enumeration = self.u8("set integer")? != 0;
                let b = self.take(4, "set integer")?;
                Call::SetInt {
                    vr,
                    name,
                    enumeration,
                    value: i32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                }
            }
            Code::SetBool => Call::SetBool {
                vr: self.u32("set boolean")?,
                name: self.name()?,
                value: self.u8("set boolean")? != 0,
            },
            Code::SetReals => {
                let vrs = self.vrs()?;
                let values = (0..vrs.len())
                    .map(|_| self.f64("set reals"))
                    .collect::<Result<_, _>>()?;
                Call::SetReals { vrs, values }
            }
            Code::GetReals => Call::GetReals { vrs: self.vrs()? },
            Code::GetBool => Call::GetBool {
                vr: self.u32("get boolean")?,
                name: self.name()?,
            },
            Code::Reset => Call::Reset,
            Code::Initialize => {
                let has = self.u8("initialize")? != 0;
                let stop = self.f64("initialize")?;
                Call::Initialize {
                    stop: has.then_some(stop),
                }
            }
            Code::DoStep => Call::DoStep {
                t: self.f64("do step")?,
                h: self.f64("do step")?,
            },
        })
    }

    /// The next result of a reply to a call that returns `expect`: values checked against the
    /// count asked for (`reals`).
    pub(super) fn result(&mut self, expect: Expect) -> Result<Result<Value, String>, String> {
        match self.u8("a result status")? {
            0 => Ok(Ok(match expect {
                Expect::None => Value::None,
                Expect::Bool => Value::Bool(self.u8("a boolean")? != 0),
                Expect::Reals(n) => {
                    let got = usize::from(self.u16("a value count")?);
                    if got != n {
                        return Err(format!("{got} values for the {n} asked for"));
                    }
                    Value::Reals((0..n).map(|_| self.f64("a value")).collect::<Result<_, _>>()?)
                }
            })),
            1 => {
                let n = self.u32("an error message")? as usize;
                let b = self.take(n, "an error message")?;
                Ok(Err(String::from_utf8_lossy(b).into_owned()))
            }
            s => Err(format!("unknown result status {s}")),
        }
    }
}

/// What a call returns, for reading its result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Expect {
    None,
    Reals(usize),
    Bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn calls() -> Vec<Call<'static>> {
        vec![
            Call::SetReal {
                vr: 3,
                name: "thrust_cmd",
                value: -0.1,
            },
            Call::SetInt {
                vr: 9,
                name: "n_rotors",
                enumeration: true,
                value: -4,
            },
            Call::SetBool {
                vr: 1,
                name: "b",
                value: true,
            },
            Call::SetReals {
                vrs: vec![1, 2],
                values: vec![f64::NAN, f64::MIN_POSITIVE],
            },
            Call::GetReals { vrs: vec![7, 8, 9] },
            Call::GetBool {
                vr: 5,
                name: "on_ground",
            },
            Call::Reset,
            Call::Initialize { stop: Some(4.5) },
            Call::Initialize { stop: None },
            Call::DoStep { t: 1.5, h: 0.005 },
        ]
    }

    fn framed(f: &mut Frame) -> Vec<u8> {
        let bytes = f.finish().to_vec();
        let n = whole_frame(&bytes).unwrap().expect("a whole frame");
        assert_eq!(n, bytes.len(), "the length prefix covers the frame exactly");
        for cut in 0..n {
            assert_eq!(whole_frame(&bytes[..cut]).unwrap(), None, "cut at {cut}");
        }
        bytes[4..].to_vec()
    }

    #[test]
    fn every_call_crosses_bit_for_bit() {
        let mut f = Frame::default();
        for c in calls() {
            f.call(&c);
        }
        let body = framed(&mut f);
        let mut c = Cursor::new(&body);
        assert_eq!(c.count().unwrap(), calls().len());
        for want in calls() {
            let got = c.call().unwrap();
            // NaN != NaN: compare the debug form, which spells the bits' value.
            assert_eq!(format!("{got:?}"), format!("{want:?}"));
        }
        assert!(c.at_end());
    }

    #[test]
    fn results_cross_and_counts_are_checked() {
        let mut f = Frame::default();
        f.result(&Ok(Value::None));
        f.result(&Ok(Value::Reals(vec![1.0, -0.0, f64::INFINITY])));
        f.result(&Ok(Value::Bool(true)));
        f.result(&Err("do step: it broke".into()));
        let body = framed(&mut f);
        let mut c = Cursor::new(&body);
        assert_eq!(c.count().unwrap(), 4);
        assert_eq!(c.result(Expect::None).unwrap(), Ok(Value::None));
        match c.result(Expect::Reals(3)).unwrap() {
            Ok(Value::Reals(x)) => {
                assert_eq!(x[0], 1.0);
                assert!(x[1] == 0.0 && x[1].is_sign_negative());
                assert_eq!(x[2], f64::INFINITY);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(c.result(Expect::Bool).unwrap(), Ok(Value::Bool(true)));
        assert_eq!(c.result(Expect::None).unwrap(), Err("do step: it broke".into()));
        assert!(c.at_end());

        // A worker that answers two values where three were asked for is caught.
        let mut f = Frame::default();
        f.result(&Ok(Value::Reals(vec![1.0, 2.0])));
        let body = framed(&mut f);
        let mut c = Cursor::new(&body);
        c.count().unwrap();
        let e = c.result(Expect::Reals(3)).unwrap_err();
        assert!(e.contains("2 values for the 3 asked for"), "{e}");
    }

    #[test]
    fn garbage_is_refused_not_read_past() {
        // Every truncation of a valid request is an error, never a panic or a wrong call.
        let mut f = Frame::default();
        for c in calls() {
            f.call(&c);
        }
        let full = framed(&mut f);
        for cut in 0..full.len() {
            let mut c = Cursor::new(&full[..cut]);
            let r = c.count().and_then(|n| (0..n).try_for_each(|_| c.call().map(drop)));
            assert!(r.is_err(), "cut at {cut} of {} was read as whole", full.len());
        }
        let mut c = Cursor::new(&[1, 0, 42]);
        c.count().unwrap();
        assert_eq!(c.call().unwrap_err(), "unknown op code 42");
        // Lengths outside [2, MAX_FRAME] are refused before anything is allocated.
        for n in [0u32, 1, MAX_FRAME as u32 + 1, u32::MAX] {
            let e = whole_frame(&n.to_le_bytes()).unwrap_err();
            assert_eq!(e.kind(), std::io::ErrorKind::InvalidData);
        }
    }
}
