//! Publishers, one-shot puts and callback subscribers, with the QoS options bus.md assigns per
//! key (reliability, congestion control, priority, express).

use std::ffi::{c_char, c_int, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, RwLock};

use zenoh::key_expr::KeyExpr;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority, Reliability};
use zenoh::sample::{Sample, SampleKind};
use zenoh::Wait;

use crate::gate::Gate;
use crate::session::{PublisherSlot, ZshimSession};
use crate::{arg_bytes, arg_str, ffi_guard, with_cstr, ShimError, ShimResult};
use crate::{ZSHIM_E_ARG, ZSHIM_E_CLOSED, ZSHIM_E_KEYEXPR, ZSHIM_E_NULL, ZSHIM_E_ZENOH, ZSHIM_OK};

/// Mirrors zshim_qos in the header; every field's 0 means zenoh's default.
#[repr(C)]
#[derive(Clone, Copy, Default)]
pub struct ZshimQos {
    pub reliability: c_int,
    pub congestion_control: c_int,
    pub priority: c_int,
    pub express: c_int,
}

pub(crate) struct Qos {
    reliability: Reliability,
    congestion: CongestionControl,
    priority: Priority,
    express: bool,
}

pub(crate) fn parse_qos(q: *const ZshimQos) -> ShimResult<Qos> {
    // SAFETY: a non-null qos pointer refers to a valid struct for the call.
    let q = if q.is_null() {
        ZshimQos::default()
    } else {
        unsafe { *q }
    };
    let reliability = match q.reliability {
        0 | 1 => Reliability::Reliable,
        2 => Reliability::BestEffort,
        v => {
            return Err(ShimError::new(
                ZSHIM_E_ARG,
                format!("reliability {v} is not 0, 1 or 2"),
            ))
        }
    };
    let congestion = match q.congestion_control {
        0 | 1 => CongestionControl::Drop,
        2 => CongestionControl::Block,
        v => {
            return Err(ShimError::new(
                ZSHIM_E_ARG,
                format!("congestion_control {v} is not 0, 1 or 2"),
            ))
        }
    };
    let priority = match q.priority {
        0 => Priority::Data,
        v @ 1..=7 => Priority::try_from(v as u8)
            .map_err(|e| ShimError::new(ZSHIM_E_ARG, format!("priority {v}: {}", crate::zmsg(e))))?,
        v => return Err(ShimError::new(ZSHIM_E_ARG, format!("priority {v} is not 0..7"))),
    };
    Ok(Qos {
        reliability,
        congestion,
        priority,
        express: q.express != 0,
    })
}

pub(crate) fn parse_key(k: &str) -> ShimResult<KeyExpr<'static>> {
    KeyExpr::try_from(k.to_string()).map_err(|e| {
        ShimError::new(
            ZSHIM_E_KEYEXPR,
            format!("invalid key expression '{k}': {}", crate::zmsg(e)),
        )
    })
}

pub(crate) fn session_ref<'a>(s: *const ZshimSession) -> ShimResult<&'a ZshimSession> {
    // SAFETY: a non-null handle came from zshim_session_open and is still open.
    let s = unsafe { s.as_ref() }.ok_or_else(|| ShimError::new(ZSHIM_E_NULL, "session is NULL"))?;
    s.check_open()?;
    Ok(s)
}

fn out_ptr<T>(out: *mut *mut T) -> ShimResult<()> {
    if out.is_null() {
        return Err(ShimError::new(ZSHIM_E_NULL, "output handle pointer is NULL"));
    }
    // SAFETY: out is non-null and points to storage for one pointer.
    unsafe { *out = std::ptr::null_mut() };
    Ok(())
}

/// Empty once undeclared by the closing session; puts then return ZSHIM_E_CLOSED.
pub struct ZshimPublisher {
    slot: Arc<PublisherSlot>,
    key: String,
}

impl ZshimPublisher {
    fn with<R>(&self, f: impl FnOnce(&Publisher<'static>) -> ShimResult<R>) -> ShimResult<R> {
        let guard = self.slot.read().unwrap_or_else(|p| p.into_inner());
        match guard.as_ref() {
            Some(p) => f(p),
            None => Err(ShimError::new(
                ZSHIM_E_CLOSED,
                format!("publisher on {}: session is closed", self.key),
            )),
        }
    }
}

#[no_mangle]
pub extern "C" fn zshim_publisher_declare(
    session: *const ZshimSession,
    key: *const c_char,
    qos: *const ZshimQos,
    out: *mut *mut ZshimPublisher,
) -> c_int {
    ffi_guard(|| {
        out_ptr(out)?;
        let s = session_ref(session)?;
        let ke = parse_key(arg_str(key, "key expression")?)?;
        let q = parse_qos(qos)?;
        let publisher = s
            .session
            .declare_publisher(ke)
            .reliability(q.reliability)
            .congestion_control(q.congestion)
            .priority(q.priority)
            .express(q.express)
            .wait()
            .map_err(|e| {
                ShimError::new(
                    ZSHIM_E_ZENOH,
                    format!("cannot declare publisher: {}", crate::zmsg(e)),
                )
            })?;
        let key = publisher.key_expr().to_string();
        let slot = Arc::new(RwLock::new(Some(publisher)));
        s.register_publisher(&slot);
        // SAFETY: checked by out_ptr.
        unsafe { *out = Box::into_raw(Box::new(ZshimPublisher { slot, key })) };
        Ok(ZSHIM_OK)
    })
}

/// Hot path: publishes len bytes on the publisher's key.
#[no_mangle]
pub extern "C" fn zshim_publisher_put(
    publisher: *const ZshimPublisher,
    data: *const u8,
    len: usize,
) -> c_int {
    ffi_guard(|| {
        // SAFETY: a non-null handle came from zshim_publisher_declare.
        let p =
            unsafe { publisher.as_ref() }.ok_or_else(|| ShimError::new(ZSHIM_E_NULL, "publisher is NULL"))?;
        let bytes = arg_bytes(data, len)?;
        p.with(|publisher| {
            publisher.put(bytes).wait().map_err(|e| {
                ShimError::new(
                    ZSHIM_E_ZENOH,
                    format!("put on {} failed: {}", p.key, crate::zmsg(e)),
                )
            })
        })?;
        Ok(ZSHIM_OK)
    })
}

/// 1 if at least one subscriber matches the publisher's key, 0 if none, negative on error.
#[no_mangle]
pub extern "C" fn zshim_publisher_matching(publisher: *const ZshimPublisher) -> c_int {
    ffi_guard(|| {
        // SAFETY: as in zshim_publisher_put.
        let p =
            unsafe { publisher.as_ref() }.ok_or_else(|| ShimError::new(ZSHIM_E_NULL, "publisher is NULL"))?;
        let st = p.with(|publisher| {
            publisher.matching_status().wait().map_err(|e| {
                ShimError::new(
                    ZSHIM_E_ZENOH,
                    format!("matching status failed: {}", crate::zmsg(e)),
                )
            })
        })?;
        Ok(st.matching() as c_int)
    })
}

#[no_mangle]
pub extern "C" fn zshim_publisher_undeclare(publisher: *mut ZshimPublisher) -> c_int {
    ffi_guard(|| {
        if publisher.is_null() {
            return Ok(ZSHIM_OK);
        }
        // SAFETY: the handle came from zshim_publisher_declare and is undeclared only once.
        let p = unsafe { Box::from_raw(publisher) };
        let taken = p.slot.write().unwrap_or_else(|e| e.into_inner()).take();
        if let Some(publisher) = taken {
            let _ = publisher.undeclare().wait();
        }
        Ok(ZSHIM_OK)
    })
}

/// One-shot put without a declared publisher.
#[no_mangle]
pub extern "C" fn zshim_put(
    session: *const ZshimSession,
    key: *const c_char,
    data: *const u8,
    len: usize,
    qos: *const ZshimQos,
) -> c_int {
    ffi_guard(|| {
        let s = session_ref(session)?;
        let ke = parse_key(arg_str(key, "key expression")?)?;
        let bytes = arg_bytes(data, len)?;
        let q = parse_qos(qos)?;
        s.session
            .put(&ke, bytes)
            .reliability(q.reliability)
            .congestion_control(q.congestion)
            .priority(q.priority)
            .express(q.express)
            .wait()
            .map_err(|e| ShimError::new(ZSHIM_E_ZENOH, format!("put on {ke} failed: {}", crate::zmsg(e))))?;
        Ok(ZSHIM_OK)
    })
}

pub type ZshimSampleCb = extern "C" fn(ctx: *mut c_void, key: *const c_char, data: *const u8, len: usize);

/// The C context pointer; the C side promises it may be used from zenoh's threads.
#[derive(Clone, Copy)]
pub(crate) struct Ctx(pub *mut c_void);
// SAFETY: the header documents that callbacks run on zenoh threads; the owner of ctx accepts that.
unsafe impl Send for Ctx {}
unsafe impl Sync for Ctx {}

pub struct ZshimSubscriber {
    subscriber: Subscriber<()>,
    gate: Arc<Gate>,
}

fn deliver(gate: &Gate, cb: ZshimSampleCb, ctx: Ctx, sample: &Sample) {
    if sample.kind() != SampleKind::Put {
        return;
    }
    let Some(_pass) = gate.enter() else { return };
    let payload = sample.payload().to_bytes();
    with_cstr(sample.key_expr().as_str(), |k| {
        cb(ctx.0, k, payload.as_ptr(), payload.len())
    });
}

#[no_mangle]
pub extern "C" fn zshim_subscriber_declare(
    session: *const ZshimSession,
    key: *const c_char,
    cb: Option<ZshimSampleCb>,
    ctx: *mut c_void,
    out: *mut *mut ZshimSubscriber,
) -> c_int {
    ffi_guard(|| {
        out_ptr(out)?;
        let s = session_ref(session)?;
        let ke = parse_key(arg_str(key, "key expression")?)?;
        let cb = cb.ok_or_else(|| ShimError::new(ZSHIM_E_NULL, "subscriber callback is NULL"))?;
        let gate = Gate::new();
        let g = gate.clone();
        let ctx = Ctx(ctx);
        let subscriber = s
            .session
            .declare_subscriber(ke)
            .callback(move |sample: Sample| {
                // A panic here would unwind into zenoh's runtime thread; contain it.
                let _ = catch_unwind(AssertUnwindSafe(|| deliver(&g, cb, ctx, &sample)));
            })
            .wait()
            .map_err(|e| {
                ShimError::new(
                    ZSHIM_E_ZENOH,
                    format!("cannot declare subscriber: {}", crate::zmsg(e)),
                )
            })?;
        s.register(&gate);
        // SAFETY: checked by out_ptr.
        unsafe { *out = Box::into_raw(Box::new(ZshimSubscriber { subscriber, gate })) };
        Ok(ZSHIM_OK)
    })
}

/// Undeclares, then waits until no callback of this subscriber is running (except one on the
/// calling thread), so ctx may be freed as soon as this returns.
#[no_mangle]
pub extern "C" fn zshim_subscriber_undeclare(subscriber: *mut ZshimSubscriber) -> c_int {
    ffi_guard(|| {
        if subscriber.is_null() {
            return Ok(ZSHIM_OK);
        }
        // SAFETY: the handle came from zshim_subscriber_declare and is undeclared only once.
        let s = unsafe { Box::from_raw(subscriber) };
        let _ = s.subscriber.undeclare().wait();
        s.gate.close();
        Ok(ZSHIM_OK)
    })
}
