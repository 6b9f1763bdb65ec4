//! C ABI over the `zenoh` crate for the C++ agent host (contract: the header
//! `../include/agent_host/bus/zenoh_shim.h`). Every exported function catches panics and reports
//! failures as a negative code plus a per-thread message; no panic ever crosses into C.

mod gate;
mod pubsub;
mod query;
mod session;

use std::cell::RefCell;
use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

pub const ZSHIM_OK: c_int = 0;
pub const ZSHIM_E_NULL: c_int = -1;
pub const ZSHIM_E_ARG: c_int = -2;
pub const ZSHIM_E_KEYEXPR: c_int = -3;
pub const ZSHIM_E_CONFIG: c_int = -4;
pub const ZSHIM_E_OPEN: c_int = -5;
pub const ZSHIM_E_ZENOH: c_int = -6;
pub const ZSHIM_E_CLOSED: c_int = -7;
pub const ZSHIM_E_PANIC: c_int = -8;

/// A failure on its way to C: the code returned and the message kept for zshim_last_error.
pub(crate) struct ShimError {
    pub code: c_int,
    pub msg: String,
}

impl ShimError {
    pub fn new(code: c_int, msg: impl Into<String>) -> Self {
        ShimError {
            code,
            msg: msg.into(),
        }
    }
}

pub(crate) type ShimResult<T> = Result<T, ShimError>;

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_last_error(msg: &str) {
    // Interior NULs would truncate the C string; replace them so the whole message survives.
    let clean = CString::new(msg.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = clean);
}

/// Runs an exported function body: Ok(v) returns v, Err and panics become negative codes.
pub(crate) fn ffi_guard<F: FnOnce() -> ShimResult<c_int>>(f: F) -> c_int {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => v,
        Ok(Err(e)) => {
            set_last_error(&e.msg);
            e.code
        }
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            set_last_error(&format!("internal error in zenoh shim: {what}"));
            ZSHIM_E_PANIC
        }
    }
}

/// Zenoh's error text without the source locations it appends (" at /path/file.rs:123."),
/// which mean nothing to a user and would leak build paths into logs.
pub(crate) fn zmsg(e: impl std::fmt::Display) -> String {
    let mut s = e.to_string();
    while let Some(start) = find_location(&s) {
        let rest = &s[start + 4..];
        let rs = rest.find(".rs:").unwrap_or(0) + 4;
        let digits = rest[rs..].bytes().take_while(u8::is_ascii_digit).count();
        let mut end = start + 4 + rs + digits;
        if s[end..].starts_with('.') {
            end += 1;
        }
        s.replace_range(start..end, "");
    }
    s.trim().to_string()
}

fn find_location(s: &str) -> Option<usize> {
    let mut from = 0;
    while let Some(i) = s[from..].find(" at ") {
        let at = from + i;
        // A location is "/abs/path/file.rs:N" (spaces allowed) or "rel/file.rs:N" (none).
        let token = s[at + 4..]
            .split(|c: char| c == ']' || c == '\n')
            .next()
            .unwrap_or("");
        if let Some(p) = token.find(".rs:") {
            let path_ok = token.starts_with('/') || !token[..p].contains(' ');
            if path_ok && token[p + 4..].starts_with(|c: char| c.is_ascii_digit()) {
                return Some(at);
            }
        }
        from = at + 4;
    }
    None
}

/// Borrows a required C string argument as UTF-8.
pub(crate) fn arg_str<'a>(p: *const c_char, what: &str) -> ShimResult<&'a str> {
    if p.is_null() {
        return Err(ShimError::new(ZSHIM_E_NULL, format!("{what} is NULL")));
    }
    // SAFETY: the caller promises a NUL-terminated string that outlives the call.
    unsafe { CStr::from_ptr(p) }
        .to_str()
        .map_err(|_| ShimError::new(ZSHIM_E_ARG, format!("{what} is not valid UTF-8")))
}

/// Borrows an optional C string argument (NULL -> None).
pub(crate) fn opt_str<'a>(p: *const c_char, what: &str) -> ShimResult<Option<&'a str>> {
    if p.is_null() {
        Ok(None)
    } else {
        arg_str(p, what).map(Some)
    }
}

/// Borrows a byte buffer argument; (NULL, 0) is the empty payload.
pub(crate) fn arg_bytes<'a>(data: *const u8, len: usize) -> ShimResult<&'a [u8]> {
    if data.is_null() {
        if len == 0 {
            return Ok(&[]);
        }
        return Err(ShimError::new(
            ZSHIM_E_NULL,
            "payload pointer is NULL but length is not 0",
        ));
    }
    // SAFETY: the caller promises len readable bytes at data for the duration of the call.
    Ok(unsafe { std::slice::from_raw_parts(data, len) })
}

/// Calls f with a NUL-terminated copy of s. Short strings use the stack, so this is reentrant
/// (a callback may publish, which may run another callback on the same thread) and cheap.
pub(crate) fn with_cstr<R>(s: &str, f: impl FnOnce(*const c_char) -> R) -> R {
    const SMALL: usize = 256;
    let bytes = s.as_bytes();
    if bytes.len() < SMALL {
        let mut buf = [0u8; SMALL];
        buf[..bytes.len()].copy_from_slice(bytes);
        f(buf.as_ptr() as *const c_char)
    } else {
        let owned = CString::new(s.replace('\0', " ")).unwrap_or_default();
        f(owned.as_ptr())
    }
}

/// Message of the last failed call made on this thread ("" if none). Valid until the next
/// failing call on the same thread.
#[no_mangle]
pub extern "C" fn zshim_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// Checks that the caller's header describes the same structs as this library: ZSHIM_OK, or
/// ZSHIM_E_ARG naming the struct whose size differs (a stale header or library).
#[no_mangle]
pub extern "C" fn zshim_abi_check(session_options_size: usize, qos_size: usize) -> c_int {
    ffi_guard(|| {
        let want = (
            std::mem::size_of::<session::ZshimSessionOptions>(),
            std::mem::size_of::<pubsub::ZshimQos>(),
        );
        if session_options_size != want.0 {
            return Err(ShimError::new(
                ZSHIM_E_ARG,
                format!(
                    "zshim_session_options is {session_options_size} bytes in the header, {} in the library",
                    want.0
                ),
            ));
        }
        if qos_size != want.1 {
            return Err(ShimError::new(
                ZSHIM_E_ARG,
                format!(
                    "zshim_qos is {qos_size} bytes in the header, {} in the library",
                    want.1
                ),
            ));
        }
        Ok(ZSHIM_OK)
    })
}

/// Returns 1 if the string is a valid Zenoh key expression, 0 if not (message in last_error),
/// negative on NULL or non-UTF-8 input.
#[no_mangle]
pub extern "C" fn zshim_keyexpr_check(key: *const c_char) -> c_int {
    ffi_guard(|| {
        let k = arg_str(key, "key expression")?;
        match pubsub::parse_key(k) {
            Ok(_) => Ok(1),
            Err(e) => {
                set_last_error(&e.msg);
                Ok(0)
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zmsg_strips_nested_source_locations() {
        let raw = "Can not bind tcp/127.0.0.1:1: [Address already in use (os error 98) at /x/y/tcp.rs:61.] at /a b/unicast.rs:338.";
        assert_eq!(
            zmsg(raw),
            "Can not bind tcp/127.0.0.1:1: [Address already in use (os error 98)]"
        );
        assert_eq!(
            zmsg("meet at noon. look at file.rs:abc"),
            "meet at noon. look at file.rs:abc"
        );
    }

    #[test]
    fn guard_turns_panics_and_errors_into_codes() {
        assert_eq!(ffi_guard(|| panic!("kaboom")), ZSHIM_E_PANIC);
        let msg = unsafe { CStr::from_ptr(zshim_last_error()) }
            .to_str()
            .unwrap()
            .to_string();
        assert!(msg.contains("kaboom"), "{msg}");
        assert_eq!(
            ffi_guard(|| Err(ShimError::new(ZSHIM_E_ARG, "bad\0arg"))),
            ZSHIM_E_ARG
        );
        let msg = unsafe { CStr::from_ptr(zshim_last_error()) }
            .to_str()
            .unwrap()
            .to_string();
        assert_eq!(msg, "bad arg");
        assert_eq!(ffi_guard(|| Ok(7)), 7);
    }

    #[test]
    fn with_cstr_terminates_short_and_long_strings() {
        for s in ["mas/pose/1".to_string(), "k/".repeat(300)] {
            let back = with_cstr(&s, |p| unsafe { CStr::from_ptr(p) }.to_str().unwrap().to_string());
            assert_eq!(back, s);
        }
    }
}
