//! Opening and closing sessions: a Zenoh JSON5 config file and/or mode and endpoint overrides,
//! with multicast scouting off unless asked for (protocol/bus.md, "Sessions and rendezvous").

use std::ffi::{c_char, c_int};
use std::path::Path;
use std::sync::{Arc, Mutex, RwLock, Weak};

use zenoh::config::EndPoint;
use zenoh::pubsub::Publisher;
use zenoh::{Config, Session, Wait};

use crate::gate::Gate;
use crate::{arg_str, ffi_guard, opt_str, ShimError, ShimResult};
use crate::{ZSHIM_E_ARG, ZSHIM_E_CONFIG, ZSHIM_E_NULL, ZSHIM_E_OPEN, ZSHIM_OK};

pub const ZSHIM_SCOUTING_DEFAULT: c_int = 0;
pub const ZSHIM_SCOUTING_OFF: c_int = 1;
pub const ZSHIM_SCOUTING_ON: c_int = 2;

/// Mirrors zshim_session_options in the header; all-zero means "zenoh defaults, scouting off".
#[repr(C)]
pub struct ZshimSessionOptions {
    pub config_file: *const c_char,
    pub mode: *const c_char,
    pub connect: *const *const c_char,
    pub n_connect: usize,
    pub listen: *const *const c_char,
    pub n_listen: usize,
    pub multicast_scouting: c_int,
}

impl ZshimSessionOptions {
    /// What a NULL options pointer stands for: nothing set (zenoh defaults, peer mode, scouting off).
    const fn unset() -> Self {
        ZshimSessionOptions {
            config_file: std::ptr::null(),
            mode: std::ptr::null(),
            connect: std::ptr::null(),
            n_connect: 0,
            listen: std::ptr::null(),
            n_listen: 0,
            multicast_scouting: ZSHIM_SCOUTING_DEFAULT,
        }
    }
}

/// A publisher slot shared by its handle and its session, so closing the session can undeclare
/// publishers first (zenoh 1.10 leaks its session state when a publisher outlives the session).
pub(crate) type PublisherSlot = RwLock<Option<Publisher<'static>>>;

/// The session handle given to C. Entities keep their own clone of the zenoh session; the
/// handle also remembers their gates (closing the session silences every callback) and their
/// publishers.
pub struct ZshimSession {
    pub(crate) session: Session,
    gates: Mutex<Vec<Weak<Gate>>>,
    publishers: Mutex<Vec<Weak<PublisherSlot>>>,
}

impl ZshimSession {
    pub(crate) fn register(&self, gate: &Arc<Gate>) {
        let mut gates = self.gates.lock().unwrap_or_else(|p| p.into_inner());
        gates.retain(|g| g.strong_count() > 0);
        gates.push(Arc::downgrade(gate));
    }

    pub(crate) fn register_publisher(&self, slot: &Arc<PublisherSlot>) {
        let mut pubs = self.publishers.lock().unwrap_or_else(|p| p.into_inner());
        pubs.retain(|p| p.strong_count() > 0);
        pubs.push(Arc::downgrade(slot));
    }

    pub(crate) fn check_open(&self) -> ShimResult<()> {
        if self.session.is_closed() {
            return Err(ShimError::new(crate::ZSHIM_E_CLOSED, "session is closed"));
        }
        Ok(())
    }
}

/// JSON string literal for insert_json5 (endpoints and modes are plain text, but quote safely).
fn json_str(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn endpoint_list(list: *const *const c_char, n: usize, what: &str) -> ShimResult<Vec<String>> {
    if n == 0 {
        return Ok(Vec::new());
    }
    if list.is_null() {
        return Err(ShimError::new(
            ZSHIM_E_NULL,
            format!("{what} endpoint list is NULL but count is {n}"),
        ));
    }
    // SAFETY: the caller promises n readable string pointers at list.
    let ptrs = unsafe { std::slice::from_raw_parts(list, n) };
    let mut out = Vec::with_capacity(n);
    for (i, &p) in ptrs.iter().enumerate() {
        let s = arg_str(p, &format!("{what} endpoint {i}"))?;
        EndPoint::try_from(s.to_string()).map_err(|e| {
            ShimError::new(
                ZSHIM_E_CONFIG,
                format!("invalid {what} endpoint '{s}': {}", crate::zmsg(e)),
            )
        })?;
        out.push(s.to_string());
    }
    Ok(out)
}

fn insert(cfg: &mut Config, key: &str, value: &str) -> ShimResult<()> {
    cfg.insert_json5(key, value).map_err(|e| {
        ShimError::new(
            ZSHIM_E_CONFIG,
            format!("cannot set Zenoh config '{key}' to {value}: {}", crate::zmsg(e)),
        )
    })
}

pub(crate) fn build_config(o: &ZshimSessionOptions) -> ShimResult<Config> {
    let file = opt_str(o.config_file, "config file path")?;
    let mut cfg = match file {
        Some(path) => {
            if !Path::new(path).is_file() {
                return Err(ShimError::new(
                    ZSHIM_E_CONFIG,
                    format!("Zenoh config file not found: {path}"),
                ));
            }
            Config::from_file(path).map_err(|e| {
                ShimError::new(
                    ZSHIM_E_CONFIG,
                    format!("bad Zenoh config file {path}: {}", crate::zmsg(e)),
                )
            })?
        }
        None => Config::default(),
    };
    let scouting = match (o.multicast_scouting, file.is_some()) {
        (ZSHIM_SCOUTING_DEFAULT, true) => None,
        (ZSHIM_SCOUTING_DEFAULT, false) | (ZSHIM_SCOUTING_OFF, _) => Some("false"),
        (ZSHIM_SCOUTING_ON, _) => Some("true"),
        (v, _) => {
            return Err(ShimError::new(
                ZSHIM_E_ARG,
                format!("multicast_scouting {v} is not 0, 1 or 2"),
            ))
        }
    };
    if let Some(v) = scouting {
        insert(&mut cfg, "scouting/multicast/enabled", v)?;
    }
    if let Some(mode) = opt_str(o.mode, "mode")? {
        if !matches!(mode, "peer" | "client" | "router") {
            return Err(ShimError::new(
                ZSHIM_E_CONFIG,
                format!("mode '{mode}' is not peer, client or router"),
            ));
        }
        insert(&mut cfg, "mode", &json_str(mode))?;
    }
    for (what, key, list, n) in [
        ("connect", "connect/endpoints", o.connect, o.n_connect),
        ("listen", "listen/endpoints", o.listen, o.n_listen),
    ] {
        let eps = endpoint_list(list, n, what)?;
        if !eps.is_empty() {
            let json: Vec<String> = eps.iter().map(|e| json_str(e)).collect();
            insert(&mut cfg, key, &format!("[{}]", json.join(",")))?;
        }
    }
    Ok(cfg)
}

/// ZSHIM_OK when Zenoh accepts the JSON5 config file at path, opening nothing; otherwise
/// ZSHIM_E_CONFIG ("Zenoh config file not found: ...", "bad Zenoh config file ...: ..."), so a
/// program can refuse a bad file at start-up, before it does anything else.
#[no_mangle]
pub extern "C" fn zshim_config_check(path: *const c_char) -> c_int {
    ffi_guard(|| {
        arg_str(path, "config file path")?;
        let o = ZshimSessionOptions { config_file: path, ..ZshimSessionOptions::unset() };
        build_config(&o)?;
        Ok(ZSHIM_OK)
    })
}

/// Opens a session. options may be NULL (zenoh defaults, peer mode, multicast scouting off).
#[no_mangle]
pub extern "C" fn zshim_session_open(
    options: *const ZshimSessionOptions,
    out: *mut *mut ZshimSession,
) -> c_int {
    ffi_guard(|| {
        if out.is_null() {
            return Err(ShimError::new(ZSHIM_E_NULL, "output session pointer is NULL"));
        }
        // SAFETY: out is non-null and points to writable storage for one pointer.
        unsafe { *out = std::ptr::null_mut() };
        let zero = ZshimSessionOptions::unset();
        // SAFETY: a non-null options pointer refers to a valid struct for the call.
        let o = if options.is_null() {
            &zero
        } else {
            unsafe { &*options }
        };
        let cfg = build_config(o)?;
        let _ = zenoh::try_init_log_from_env();
        let session = zenoh::open(cfg).wait().map_err(|e| {
            ShimError::new(
                ZSHIM_E_OPEN,
                format!("cannot open Zenoh session: {}", crate::zmsg(e)),
            )
        })?;
        let handle = Box::new(ZshimSession {
            session,
            gates: Mutex::new(Vec::new()),
            publishers: Mutex::new(Vec::new()),
        });
        // SAFETY: see above.
        unsafe { *out = Box::into_raw(handle) };
        Ok(ZSHIM_OK)
    })
}

/// Closes the session, waits for all in-flight callbacks of its entities, frees the handle.
/// Entity handles stay valid (inert) and must still be undeclared to free them.
#[no_mangle]
pub extern "C" fn zshim_session_close(session: *mut ZshimSession) -> c_int {
    ffi_guard(|| {
        if session.is_null() {
            return Ok(ZSHIM_OK);
        }
        // SAFETY: the handle came from zshim_session_open and is closed only once.
        let handle = unsafe { Box::from_raw(session) };
        let pubs = std::mem::take(&mut *handle.publishers.lock().unwrap_or_else(|p| p.into_inner()));
        for slot in pubs.iter().filter_map(Weak::upgrade) {
            let taken = slot.write().unwrap_or_else(|p| p.into_inner()).take();
            if let Some(p) = taken {
                let _ = p.undeclare().wait();
            }
        }
        let closed = handle.session.close().wait();
        let gates = std::mem::take(&mut *handle.gates.lock().unwrap_or_else(|p| p.into_inner()));
        for g in gates.iter().filter_map(Weak::upgrade) {
            g.close();
        }
        closed.map_err(|e| {
            ShimError::new(
                crate::ZSHIM_E_ZENOH,
                format!("error while closing session: {}", crate::zmsg(e)),
            )
        })?;
        Ok(ZSHIM_OK)
    })
}

/// Writes the session's Zenoh id (hex) into buf; returns its length or a negative code.
#[no_mangle]
pub extern "C" fn zshim_session_zid(session: *const ZshimSession, buf: *mut c_char, len: usize) -> c_int {
    ffi_guard(|| {
        // SAFETY: a non-null handle came from zshim_session_open.
        let s = unsafe { session.as_ref() }.ok_or_else(|| ShimError::new(ZSHIM_E_NULL, "session is NULL"))?;
        let zid = s.session.zid().to_string();
        if buf.is_null() || len <= zid.len() {
            return Err(ShimError::new(
                ZSHIM_E_ARG,
                format!("buffer too small for zid ({} bytes)", zid.len() + 1),
            ));
        }
        // SAFETY: buf has len > zid.len() writable bytes.
        unsafe {
            std::ptr::copy_nonoverlapping(zid.as_ptr(), buf as *mut u8, zid.len());
            *buf.add(zid.len()) = 0;
        }
        Ok(zid.len() as c_int)
    })
}
