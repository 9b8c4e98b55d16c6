//! The worker's side: the process `autotuner plant-worker --fmu FILE --socket PATH` holds one
//! instance of the plant FMU and makes the calls the tuner sends, batch after batch.
//!
//! It connects to the tuner's socket, imports and instantiates the FMU, says whether that
//! worked (the ready reply), then serves until the tuner closes the socket. If the tuner dies
//! while a call hangs in the FMU, a watchdog thread sees the worker re-parented and ends the
//! process, so no worker outlives its tuner.

use super::channel::Channel;
use super::wire::{Call, Cursor, Frame, Value};
use crate::cosim::fmu::instance::{Calls, Instance};
use crate::cosim::fmu::loader::Model;
use crate::error::Error;
use std::os::unix::net::UnixStream;
use std::path::Path;
use std::time::Duration;

/// How often the worker checks that its tuner is alive.
const ORPHAN_CHECK: Duration = Duration::from_millis(200);

/// Serves the plant `fmu` to the tuner listening on `socket`; returns when the tuner closes the
/// socket, or why it could not serve.
pub fn serve(fmu: &Path, socket: &Path) -> Result<(), String> {
    let parent = std::os::unix::process::parent_id();
    std::thread::spawn(move || loop {
        std::thread::sleep(ORPHAN_CHECK);
        if std::os::unix::process::parent_id() != parent {
            // The tuner is gone (this process was re-parented): nobody will read the answer.
            std::process::exit(3);
        }
    });
    let stream = UnixStream::connect(socket).map_err(|e| format!("connecting to {}: {e}", socket.display()))?;
    let mut channel = Channel::new(stream).map_err(|e| format!("socket: {e}"))?;
    let mut reply = Frame::default();
    let instance = Model::load(fmu).and_then(|m| m.instantiate("plant"));
    let mut instance = match instance {
        Ok(i) => {
            reply.result(&Ok(Value::None));
            i
        }
        Err(e) => {
            reply.result(&Err(message(e)));
            channel.send(reply.finish(), None).map_err(|e| format!("socket: {e}"))?;
            return Ok(());
        }
    };
    channel.send(reply.finish(), None).map_err(|e| format!("socket: {e}"))?;
    let mut body = Vec::new();
    while channel
        .recv(&mut body, None)
        .map_err(|e| format!("reading a request: {e}"))?
    {
        reply.clear();
        batch(&mut instance, &body, &mut reply);
        channel.send(reply.finish(), None).map_err(|e| format!("socket: {e}"))?;
    }
    Ok(())
}

/// Makes the calls of one request, in order, up to the first that fails.
fn batch(instance: &mut Instance, body: &[u8], reply: &mut Frame) {
    let mut c = Cursor::new(body);
    let n = match c.count() {
        Ok(n) => n,
        Err(e) => return reply.result(&Err(format!("bad request: {e}"))),
    };
    for _ in 0..n {
        let r = match c.call() {
            Ok(call) => make(instance, call).map_err(message),
            Err(e) => Err(format!("bad request: {e}")),
        };
        let failed = r.is_err();
        reply.result(&r);
        if failed {
            return;
        }
    }
    if !c.at_end() {
        reply.result(&Err("bad request: bytes after the last call".into()));
    }
}

fn make(i: &mut Instance, call: Call<'_>) -> crate::error::Result<Value> {
    match call {
        Call::SetReal { vr, name, value } => i.set_real_named(vr, name, value).map(|_| Value::None),
        Call::SetInt {
            vr,
            name,
            enumeration,
            value,
        } => i.set_int_named(vr, name, enumeration, value).map(|_| Value::None),
        Call::SetBool { vr, name, value } => i.set_bool_named(vr, name, value).map(|_| Value::None),
        Call::SetReals { vrs, values } => i.set_reals(&vrs, &values).map(|_| Value::None),
        Call::GetReals { vrs } => {
            let mut x = vec![0.0; vrs.len()];
            i.get_reals(&vrs, &mut x).map(|_| Value::Reals(x))
        }
        Call::GetBool { vr, name } => i.get_bool_named(vr, name).map(Value::Bool),
        Call::Reset => i.reset().map(|_| Value::None),
        Call::Initialize { stop } => i.initialize(stop).map(|_| Value::None),
        Call::DoStep { t, h } => i.do_step(t, h).map(|_| Value::None),
    }
}

/// The part of an error the tuner does not know already: an FMU error's message (the tuner
/// adds the FMU's label, as for an in-process instance).
fn message(e: Error) -> String {
    match e {
        Error::Fmu { message, .. } => message,
        other => other.to_string(),
    }
}
