//! The tuner's side: [`Remote`], a plant instance that lives in a worker process, behind the
//! same [`Calls`] as an in-process one.
//!
//! Calls that return nothing are queued and sent with the next call that returns values (or
//! with initialisation, where a run's start values are checked), one round trip a controller
//! period. A worker that dies (its socket closes) or does not answer within the timeout (it is
//! killed) becomes an [`Error::Fmu`] naming the FMU, the worker, how it ended, the call in
//! flight with its simulation time, the run (scenario, noise seed, gains) and the worker's last
//! output; it is counted, reported on stderr, and every later call fails at once, so the
//! per-thread pool drops this instance and the next run starts a new worker.

use super::channel::Channel;
use super::wire::{Call, Cursor, Expect, Frame, Value};
use super::{Isolation, Report};
use crate::cosim::fmu::contract::Var;
use crate::cosim::fmu::instance::Calls;
use crate::error::{Error, Result};
use std::collections::VecDeque;
use std::io::{ErrorKind, Read};
use std::os::unix::net::{UnixListener, UnixStream};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The least time a worker gets to start (import and instantiate the FMU; a pythonfmu plant
/// starts an interpreter): the call timeout, if longer.
const START_TIME: Duration = Duration::from_secs(30);
/// How long a worker whose socket closed gets to exit before it is killed.
const EXIT_TIME: Duration = Duration::from_secs(2);
/// The worker output kept for reports \[bytes\].
const TAIL_BYTES: usize = 4096;
/// Lines of it a report shows.
const TAIL_LINES: usize = 12;
/// The most calls queued before they are sent (a run's start values are about 20).
const MAX_QUEUED: usize = 1024;

/// A call sent and not yet answered, for decoding its result and naming it in a report.
#[derive(Debug, Clone, Copy)]
enum Sent {
    /// The worker's import and instantiation of the FMU (its ready reply).
    Start,
    Set(&'static str),
    SetReals(usize),
    GetReals(usize),
    GetBool(&'static str),
    Reset,
    Initialize,
    DoStep(f64, f64),
}

impl Sent {
    fn expect(self) -> Expect {
        match self {
            Sent::GetReals(n) => Expect::Reals(n),
            Sent::GetBool(_) => Expect::Bool,
            _ => Expect::None,
        }
    }

    fn describe(self) -> String {
        match self {
            Sent::Start => "its start (import and instantiation)".into(),
            Sent::Set(name) => format!("set {name}"),
            Sent::SetReals(n) => format!("set {n} reals"),
            Sent::GetReals(n) => format!("get {n} reals"),
            Sent::GetBool(name) => format!("get {name}"),
            Sent::Reset => "reset".into(),
            Sent::Initialize => "initialization".into(),
            Sent::DoStep(t, h) => format!("do step t = {t} s, h = {h} s"),
        }
    }
}

/// The worker's stdout and stderr, last [`TAIL_BYTES`] of them.
type Tail = Arc<Mutex<VecDeque<u8>>>;

/// A plant instance in a worker process.
pub struct Remote {
    label: String,
    child: Child,
    channel: Channel,
    timeout: Duration,
    request: Frame,
    sent: Vec<Sent>,
    body: Vec<u8>,
    tail: Tail,
    /// The run the calls belong to ([`Calls::begin_run`]).
    run: String,
    /// Why the worker is gone, once it is.
    dead: Option<Error>,
    /// Worker failures of the set this instance belongs to (counted once it is ready).
    failures: Arc<AtomicU64>,
    /// Where a failed run's report goes.
    report: Report,
    ready: bool,
    /// Holds the socket's directory.
    _dir: tempfile::TempDir,
}

impl std::fmt::Debug for Remote {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Remote")
            .field("label", &self.label)
            .field("pid", &self.child.id())
            .finish()
    }
}

impl Remote {
    /// Starts a worker for the plant `fmu` (`label` names it in errors) and waits until it has
    /// instantiated the FMU. Its failures are counted in `failures`.
    pub(in crate::cosim::fmu) fn start(
        iso: &Isolation,
        fmu: &Path,
        label: String,
        failures: Arc<AtomicU64>,
    ) -> Result<Self> {
        let fail = |m: String| Error::Fmu {
            fmu: label.clone(),
            message: m,
        };
        let dir = tempfile::Builder::new()
            .prefix("autotuner-worker")
            .tempdir()
            .map_err(|e| fail(format!("plant worker: a socket directory: {e}")))?;
        let socket = dir.path().join("plant.sock");
        let listener = UnixListener::bind(&socket).map_err(|e| fail(format!("plant worker: socket: {e}")))?;
        let mut child = Command::new(&iso.worker)
            .arg("plant-worker")
            .arg("--fmu")
            .arg(fmu)
            .arg("--socket")
            .arg(&socket)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            // Its own process group: a Ctrl-C at the terminal reaches the tuner, which stops
            // its workers itself.
            .process_group(0)
            .spawn()
            .map_err(|e| fail(format!("cannot start the plant worker {}: {e}", iso.worker.display())))?;
        let tail: Tail = Arc::default();
        for pipe in [
            child.stdout.take().map(|p| Box::new(p) as Box<dyn Read + Send>),
            child.stderr.take().map(|p| Box::new(p) as Box<dyn Read + Send>),
        ]
        .into_iter()
        .flatten()
        {
            let tail = Arc::clone(&tail);
            std::thread::spawn(move || collect(pipe, &tail));
        }
        let start_time = iso.timeout.max(START_TIME);
        let stream = match accept(&listener, &mut child, start_time) {
            Ok(s) => s,
            Err(how) => {
                let _ = child.kill();
                let status = child.wait().ok();
                return Err(fail(format!(
                    "the plant worker {} did not start: {how}{}{}",
                    iso.worker.display(),
                    status.map(|s| format!(" ({})", ended(s))).unwrap_or_default(),
                    output(&tail, true),
                )));
            }
        };
        let channel = Channel::new(stream).map_err(|e| fail(format!("plant worker: socket: {e}")))?;
        let mut r = Remote {
            label: label.clone(),
            child,
            channel,
            timeout: iso.timeout,
            request: Frame::default(),
            sent: Vec::new(),
            body: Vec::new(),
            tail,
            run: String::new(),
            dead: None,
            failures,
            report: iso.report.clone(),
            ready: false,
            _dir: dir,
        };
        // The ready reply: one result, the FMU's import and instantiation.
        r.sent.push(Sent::Start);
        let ready = r.receive(start_time).and_then(|mut results| match results.pop() {
            Some(Err(m)) => Err(Error::Fmu {
                fmu: label.clone(),
                message: m,
            }),
            _ => Ok(()),
        });
        if let Err(e) = ready {
            // Not a failure of a run: the FMU cannot be served at all.
            return Err(match e {
                Error::Fmu { message, .. } if r.dead.is_none() => fail(message),
                other => other,
            });
        }
        r.ready = true;
        Ok(r)
    }

    fn queue(&mut self, call: &Call<'_>, sent: Sent) -> Result<()> {
        if let Some(e) = &self.dead {
            return Err(copy(e));
        }
        if self.sent.len() >= MAX_QUEUED {
            // A frame counts its calls in 16 bits: send what is queued first.
            self.flush()?;
        }
        self.request.call(call);
        self.sent.push(sent);
        Ok(())
    }

    /// Sends the queued calls and returns the last one's value (the calls before it return
    /// nothing; the first that failed is the error, named as in-process).
    fn flush(&mut self) -> Result<Value> {
        if let Some(e) = &self.dead {
            return Err(copy(e));
        }
        let deadline = Instant::now() + self.timeout;
        match self.channel.send(self.request.finish(), Some(deadline)) {
            Ok(()) => {}
            Err(e) if e.kind() == ErrorKind::TimedOut => {
                let _ = self.child.kill();
                return Err(self.lost(&self.timed_out()));
            }
            Err(e) => return Err(self.lost(&format!("its socket broke ({e})"))),
        }
        self.request.clear();
        let results = self.receive(self.timeout)?;
        let mut last = Value::None;
        for r in results {
            match r {
                Ok(v) => last = v,
                Err(message) => {
                    return Err(Error::Fmu {
                        fmu: self.label.clone(),
                        message,
                    })
                }
            }
        }
        Ok(last)
    }

    /// What a worker that did not answer in time is said to have done.
    fn timed_out(&self) -> String {
        format!(
            "did not answer within {} s (--fmu-timeout) and was killed",
            self.timeout.as_secs_f64()
        )
    }

    /// Reads the reply to the calls in `sent` (emptied), waiting at most `limit`.
    fn receive(&mut self, limit: Duration) -> Result<Vec<std::result::Result<Value, String>>> {
        let deadline = Some(Instant::now() + limit);
        let ok = match self.channel.recv(&mut self.body, deadline) {
            Ok(true) => None,
            Ok(false) => Some("died".to_string()),
            Err(e) if e.kind() == ErrorKind::UnexpectedEof => Some("died".to_string()),
            Err(e) if e.kind() == ErrorKind::TimedOut => {
                let _ = self.child.kill();
                Some(if self.ready {
                    self.timed_out()
                } else {
                    format!("did not start within {} s and was killed", limit.as_secs_f64())
                })
            }
            Err(e) if e.kind() == ErrorKind::InvalidData => {
                let _ = self.child.kill();
                Some(format!("answered garbage ({e}) and was killed"))
            }
            Err(e) => Some(format!("its socket broke ({e})")),
        };
        if let Some(how) = ok {
            return Err(self.lost(&how));
        }
        let mut c = Cursor::new(&self.body);
        let decoded = c.count().and_then(|n| {
            if n == 0 || n > self.sent.len() {
                return Err(format!("{n} results for {} calls", self.sent.len()));
            }
            let mut out = Vec::with_capacity(n);
            for (i, s) in self.sent.iter().take(n).enumerate() {
                let r = c.result(s.expect())?;
                let failed = r.is_err();
                out.push(r);
                if failed {
                    break;
                }
                if i + 1 == n && n < self.sent.len() {
                    return Err(format!("{n} results for {} calls, none failed", self.sent.len()));
                }
            }
            if !c.at_end() {
                return Err("bytes after the last result".into());
            }
            Ok(out)
        });
        match decoded {
            Ok(out) => {
                self.sent.clear();
                Ok(out)
            }
            Err(e) => {
                let _ = self.child.kill();
                Err(self.lost(&format!("answered garbage ({e}) and was killed")))
            }
        }
    }

    /// The worker is gone: waits for it, counts and reports the failure, and keeps it as the
    /// answer to every later call.
    #[cold]
    fn lost(&mut self, how: &str) -> Error {
        let status = wait(&mut self.child);
        // A worker that was killed for an answer it did not give ended as killed: say only why.
        let status = if how.ends_with("was killed") {
            String::new()
        } else {
            format!(" ({status})")
        };
        let call = match self.sent.iter().rev().find(|s| matches!(s, Sent::DoStep(..))) {
            Some(step) => step.describe(),
            None => self
                .sent
                .last()
                .map(|s| s.describe())
                .unwrap_or_else(|| "no call".into()),
        };
        let calls: Vec<String> = self.sent.iter().map(|s| s.describe()).collect();
        let message = format!(
            "plant worker (pid {}) {how}{}: in {call} (calls in flight: {}); run: {}{}",
            self.child.id(),
            status,
            calls.join(", "),
            if self.run.is_empty() { "none yet" } else { &self.run },
            output(&self.tail, true),
        );
        self.sent.clear();
        self.request.clear();
        let e = Error::Fmu {
            fmu: self.label.clone(),
            message,
        };
        if self.ready {
            self.failures.fetch_add(1, Ordering::Relaxed);
            self.report.line(&format!(
                "warning: {e}; the run is scored as failed and the next run starts a new worker"
            ));
        }
        self.dead = Some(copy(&e));
        e
    }
}

impl Calls for Remote {
    fn label(&self) -> &str {
        &self.label
    }

    fn set_real(&mut self, var: Var, value: f64) -> Result<()> {
        self.queue(
            &Call::SetReal {
                vr: var.vr,
                name: var.name,
                value,
            },
            Sent::Set(var.name),
        )
    }

    fn set_int(&mut self, var: Var, value: i32) -> Result<()> {
        self.queue(
            &Call::SetInt {
                vr: var.vr,
                name: var.name,
                enumeration: var.enumeration,
                value,
            },
            Sent::Set(var.name),
        )
    }

    fn set_bool(&mut self, var: Var, value: bool) -> Result<()> {
        self.queue(
            &Call::SetBool {
                vr: var.vr,
                name: var.name,
                value,
            },
            Sent::Set(var.name),
        )
    }

    fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        let call = Call::SetReals {
            vrs: vrs.to_vec(),
            values: values.to_vec(),
        };
        self.queue(&call, Sent::SetReals(vrs.len()))
    }

    fn get_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()> {
        self.queue(&Call::GetReals { vrs: vrs.to_vec() }, Sent::GetReals(vrs.len()))?;
        match self.flush()? {
            Value::Reals(x) if x.len() == out.len() => {
                out.copy_from_slice(&x);
                Ok(())
            }
            _ => Err(Error::Fmu {
                fmu: self.label.clone(),
                message: format!("get value references {vrs:?}: {} places for the values", out.len()),
            }),
        }
    }

    fn get_bool(&mut self, var: Var) -> Result<bool> {
        self.queue(
            &Call::GetBool {
                vr: var.vr,
                name: var.name,
            },
            Sent::GetBool(var.name),
        )?;
        match self.flush()? {
            Value::Bool(b) => Ok(b),
            other => Err(Error::Fmu {
                fmu: self.label.clone(),
                message: format!("get {} (vr {}): the worker answered {other:?}", var.name, var.vr),
            }),
        }
    }

    fn reset(&mut self) -> Result<()> {
        self.queue(&Call::Reset, Sent::Reset)
    }

    fn initialize(&mut self, stop: Option<f64>) -> Result<()> {
        self.queue(&Call::Initialize { stop }, Sent::Initialize)?;
        self.flush().map(drop)
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        self.queue(&Call::DoStep { t, h }, Sent::DoStep(t, h))
    }

    fn begin_run(&mut self, run: &dyn Fn() -> String) {
        self.run = run();
    }
}

impl Drop for Remote {
    /// Closes the socket (the worker frees its instance and exits) and reaps the worker, killing
    /// it if it does not exit in `EXIT_TIME`.
    fn drop(&mut self) {
        self.channel.shutdown();
        wait(&mut self.child);
    }
}

/// Accepts the worker's connection, or says why it did not come within `limit`.
fn accept(listener: &UnixListener, child: &mut Child, limit: Duration) -> std::result::Result<UnixStream, String> {
    listener.set_nonblocking(true).map_err(|e| format!("socket: {e}"))?;
    let until = Instant::now() + limit;
    loop {
        match listener.accept() {
            Ok((s, _)) => {
                s.set_nonblocking(false).map_err(|e| format!("socket: {e}"))?;
                return Ok(s);
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => {}
            Err(e) => return Err(format!("socket: {e}")),
        }
        if let Ok(Some(_)) = child.try_wait() {
            return Err("it exited before it connected".into());
        }
        if Instant::now() > until {
            return Err(format!("it did not connect within {} s", limit.as_secs_f64()));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Waits up to [`EXIT_TIME`] for the worker to exit, kills it if it has not, and says how it
/// ended.
fn wait(child: &mut Child) -> String {
    let until = Instant::now() + EXIT_TIME;
    loop {
        match child.try_wait() {
            Ok(Some(s)) => return ended(s),
            Ok(None) if Instant::now() < until => std::thread::sleep(Duration::from_millis(5)),
            _ => {
                let _ = child.kill();
                return match child.wait() {
                    Ok(s) => ended(s),
                    Err(e) => format!("its end unknown ({e})"),
                };
            }
        }
    }
}

/// How a worker ended, in words.
fn ended(s: ExitStatus) -> String {
    if let Some(sig) = s.signal() {
        let name = match sig {
            4 => " (SIGILL)",
            6 => " (SIGABRT)",
            7 => " (SIGBUS)",
            8 => " (SIGFPE)",
            9 => " (SIGKILL)",
            11 => " (SIGSEGV)",
            13 => " (SIGPIPE)",
            15 => " (SIGTERM)",
            _ => "",
        };
        format!("killed by signal {sig}{name}")
    } else {
        match s.code() {
            Some(c) => format!("exit status {c}"),
            None => "ended".into(),
        }
    }
}

/// Copies the worker's output into `tail`, keeping the last [`TAIL_BYTES`].
fn collect(mut pipe: Box<dyn Read + Send>, tail: &Mutex<VecDeque<u8>>) {
    let mut buf = [0u8; 1024];
    while let Ok(n) = pipe.read(&mut buf) {
        if n == 0 {
            break;
        }
        let Ok(mut t) = tail.lock() else { break };
        t.extend(&buf[..n]);
        let excess = t.len().saturating_sub(TAIL_BYTES);
        t.drain(..excess);
    }
}

/// The worker's last output lines for a report ("; its last output: ..."), or nothing. `settle`
/// gives the collecting threads a moment to read what a worker that just exited wrote.
fn output(tail: &Tail, settle: bool) -> String {
    if settle {
        std::thread::sleep(Duration::from_millis(50));
    }
    let text = match tail.lock() {
        Ok(t) => String::from_utf8_lossy(&t.iter().copied().collect::<Vec<u8>>()).into_owned(),
        Err(_) => return String::new(),
    };
    let lines: Vec<&str> = text.lines().map(str::trim_end).filter(|l| !l.is_empty()).collect();
    if lines.is_empty() {
        return "; it wrote nothing".into();
    }
    let from = lines.len().saturating_sub(TAIL_LINES);
    format!("; its last output: {}", lines[from..].join(" | "))
}

/// An FMU error again (the worker's death is the answer to every later call).
fn copy(e: &Error) -> Error {
    match e {
        Error::Fmu { fmu, message } => Error::Fmu {
            fmu: fmu.clone(),
            message: message.clone(),
        },
        other => Error::Fmu {
            fmu: String::new(),
            message: other.to_string(),
        },
    }
}
