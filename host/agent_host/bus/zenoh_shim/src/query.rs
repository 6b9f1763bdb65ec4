//! Queryables (served with a C callback that replies while it runs) and get, which blocks the
//! caller until all replies are in or the timeout passes (late-joiner requests such as
//! `<p>/map/current` and `<p>/event/last`, protocol/bus.md).

use std::ffi::{c_char, c_int, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;
use std::time::Duration;

use zenoh::query::{Query, Queryable};
use zenoh::Wait;

use crate::gate::Gate;
use crate::pubsub::{parse_key, session_ref, Ctx};
use crate::session::ZshimSession;
use crate::{arg_bytes, arg_str, ffi_guard, opt_str, with_cstr, ShimError};
use crate::{ZSHIM_E_ARG, ZSHIM_E_NULL, ZSHIM_E_ZENOH, ZSHIM_OK};

/// Valid only during the queryable callback it is passed to.
pub struct ZshimQuery<'a> {
    query: &'a Query,
}

pub type ZshimQueryCb = extern "C" fn(
    ctx: *mut c_void,
    query: *const ZshimQuery<'_>,
    key: *const c_char,
    parameters: *const c_char,
    payload: *const u8,
    len: usize,
);

pub type ZshimReplyCb =
    extern "C" fn(ctx: *mut c_void, key: *const c_char, data: *const u8, len: usize, is_error: c_int);

pub struct ZshimQueryable {
    queryable: Queryable<()>,
    gate: Arc<Gate>,
}

fn serve(gate: &Gate, cb: ZshimQueryCb, ctx: Ctx, query: &Query) {
    let Some(_pass) = gate.enter() else { return };
    let payload = query.payload().map(|p| p.to_bytes());
    let (ptr, len) = match &payload {
        Some(p) => (p.as_ptr(), p.len()),
        None => (std::ptr::null(), 0),
    };
    let handle = ZshimQuery { query };
    let params = query.parameters().as_str().to_string();
    with_cstr(query.key_expr().as_str(), |k| {
        with_cstr(&params, |p| cb(ctx.0, &handle, k, p, ptr, len));
    });
}

#[no_mangle]
pub extern "C" fn zshim_queryable_declare(
    session: *const ZshimSession,
    key: *const c_char,
    cb: Option<ZshimQueryCb>,
    ctx: *mut c_void,
    out: *mut *mut ZshimQueryable,
) -> c_int {
    ffi_guard(|| {
        if out.is_null() {
            return Err(ShimError::new(ZSHIM_E_NULL, "output handle pointer is NULL"));
        }
        // SAFETY: out is non-null.
        unsafe { *out = std::ptr::null_mut() };
        let s = session_ref(session)?;
        let ke = parse_key(arg_str(key, "key expression")?)?;
        let cb = cb.ok_or_else(|| ShimError::new(ZSHIM_E_NULL, "queryable callback is NULL"))?;
        let gate = Gate::new();
        let g = gate.clone();
        let ctx = Ctx(ctx);
        let queryable = s
            .session
            .declare_queryable(ke)
            .callback(move |query: Query| {
                let _ = catch_unwind(AssertUnwindSafe(|| serve(&g, cb, ctx, &query)));
                // Dropping the query here sends the final response to the querier.
            })
            .wait()
            .map_err(|e| {
                ShimError::new(
                    ZSHIM_E_ZENOH,
                    format!("cannot declare queryable: {}", crate::zmsg(e)),
                )
            })?;
        s.register(&gate);
        // SAFETY: out is non-null.
        unsafe { *out = Box::into_raw(Box::new(ZshimQueryable { queryable, gate })) };
        Ok(ZSHIM_OK)
    })
}

/// Replies with bytes; key NULL means the query's key expression. Call only inside the callback.
#[no_mangle]
pub extern "C" fn zshim_query_reply(
    query: *const ZshimQuery<'_>,
    key: *const c_char,
    data: *const u8,
    len: usize,
) -> c_int {
    ffi_guard(|| {
        // SAFETY: the pointer was passed to the running callback and is valid during it.
        let q = unsafe { query.as_ref() }.ok_or_else(|| ShimError::new(ZSHIM_E_NULL, "query is NULL"))?;
        let bytes = arg_bytes(data, len)?;
        let ke = match opt_str(key, "reply key expression")? {
            Some(k) => parse_key(k)?,
            None => q.query.key_expr().clone(),
        };
        q.query.reply(ke.clone(), bytes).wait().map_err(|e| {
            ShimError::new(ZSHIM_E_ZENOH, format!("reply on {ke} failed: {}", crate::zmsg(e)))
        })?;
        Ok(ZSHIM_OK)
    })
}

/// Replies with an error payload (the querier sees is_error = 1).
#[no_mangle]
pub extern "C" fn zshim_query_reply_err(query: *const ZshimQuery<'_>, data: *const u8, len: usize) -> c_int {
    ffi_guard(|| {
        // SAFETY: as in zshim_query_reply.
        let q = unsafe { query.as_ref() }.ok_or_else(|| ShimError::new(ZSHIM_E_NULL, "query is NULL"))?;
        let bytes = arg_bytes(data, len)?;
        q.query
            .reply_err(bytes)
            .wait()
            .map_err(|e| ShimError::new(ZSHIM_E_ZENOH, format!("error reply failed: {}", crate::zmsg(e))))?;
        Ok(ZSHIM_OK)
    })
}

#[no_mangle]
pub extern "C" fn zshim_queryable_undeclare(queryable: *mut ZshimQueryable) -> c_int {
    ffi_guard(|| {
        if queryable.is_null() {
            return Ok(ZSHIM_OK);
        }
        // SAFETY: the handle came from zshim_queryable_declare and is undeclared only once.
        let q = unsafe { Box::from_raw(queryable) };
        let _ = q.queryable.undeclare().wait();
        q.gate.close();
        Ok(ZSHIM_OK)
    })
}

/// Sends a query and calls cb on the calling thread for each reply until all queryables have
/// answered or timeout_ms passes (0: the config's default, 10 s). Returns the reply count.
#[no_mangle]
pub extern "C" fn zshim_get(
    session: *const ZshimSession,
    selector: *const c_char,
    payload: *const u8,
    len: usize,
    timeout_ms: u32,
    cb: Option<ZshimReplyCb>,
    ctx: *mut c_void,
) -> c_int {
    ffi_guard(|| {
        let s = session_ref(session)?;
        let sel = arg_str(selector, "selector")?;
        let key_part = sel.split('?').next().unwrap_or("");
        parse_key(key_part)?;
        let cb = cb.ok_or_else(|| ShimError::new(ZSHIM_E_NULL, "reply callback is NULL"))?;
        let bytes = arg_bytes(payload, len)?;
        let mut builder = s.session.get(sel);
        if !bytes.is_empty() {
            builder = builder.payload(bytes);
        }
        if timeout_ms > 0 {
            builder = builder.timeout(Duration::from_millis(timeout_ms as u64));
        }
        let replies = builder
            .wait()
            .map_err(|e| ShimError::new(ZSHIM_E_ZENOH, format!("get on {sel} failed: {}", crate::zmsg(e))))?;
        let mut count: c_int = 0;
        while let Ok(reply) = replies.recv() {
            match reply.result() {
                Ok(sample) => {
                    let data = sample.payload().to_bytes();
                    with_cstr(sample.key_expr().as_str(), |k| {
                        cb(ctx, k, data.as_ptr(), data.len(), 0)
                    });
                }
                Err(err) => {
                    let data = err.payload().to_bytes();
                    with_cstr("", |k| cb(ctx, k, data.as_ptr(), data.len(), 1));
                }
            }
            count = count
                .checked_add(1)
                .ok_or_else(|| ShimError::new(ZSHIM_E_ARG, "too many replies"))?;
        }
        Ok(count)
    })
}
