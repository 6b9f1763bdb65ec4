/* C ABI of the Rust zenoh shim (host/agent_host/bus/zenoh_shim, over the zenoh crate 1.10.2, the
 * same minor as the Python eclipse-zenoh package). C++ code uses the RAII wrappers in bus.hpp.
 *
 * Conventions
 * - Every function returns an int: 0 (ZSHIM_OK) or a value >= 0 documented per function on
 *   success, a negative ZSHIM_E_* code on failure. After a failure, zshim_last_error() gives a
 *   human-readable message for the calling thread (valid until that thread's next failure).
 * - No function crashes on bad input: NULL handles, NULL strings, invalid key expressions,
 *   non-UTF-8 strings and out-of-range options all return error codes. Rust panics are caught
 *   inside the shim and reported as ZSHIM_E_PANIC.
 * - Handles are opaque and owned by the caller; each *_declare / open has exactly one matching
 *   *_undeclare / close, which frees the handle. Passing NULL to those is a no-op.
 * - Strings are NUL-terminated UTF-8 and only borrowed for the duration of the call. Byte
 *   buffers (data, len) are borrowed too; (NULL, 0) is the empty payload.
 * - Callbacks run on zenoh's threads (sample and query callbacks) or on the caller's thread
 *   (get replies). Their key/data pointers are valid only while the callback runs. A callback
 *   must not throw (C++), and must not call zshim_get (it would block a zenoh thread).
 */
#ifndef AGENT_HOST_BUS_ZENOH_SHIM_H
#define AGENT_HOST_BUS_ZENOH_SHIM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Result codes. */
#define ZSHIM_OK 0
#define ZSHIM_E_NULL (-1)    /* a required pointer argument was NULL */
#define ZSHIM_E_ARG (-2)     /* an argument is out of range or not UTF-8 */
#define ZSHIM_E_KEYEXPR (-3) /* invalid key expression or selector */
#define ZSHIM_E_CONFIG (-4)  /* config file missing or invalid (bad JSON5, unknown key), bad mode or endpoint syntax */
#define ZSHIM_E_OPEN (-5)    /* zenoh could not open the session (endpoint in use, cannot connect) */
#define ZSHIM_E_ZENOH (-6)   /* a zenoh operation failed */
#define ZSHIM_E_CLOSED (-7)  /* the session is already closed */
#define ZSHIM_E_PANIC (-8)   /* internal error caught at the boundary */

typedef struct ZshimSession zshim_session;
typedef struct ZshimPublisher zshim_publisher;
typedef struct ZshimSubscriber zshim_subscriber;
typedef struct ZshimQueryable zshim_queryable;
typedef struct ZshimQuery zshim_query;

/* Message of the last failed call on this thread, "" if none. Never NULL. */
const char *zshim_last_error(void);

/* 1 if key is a valid Zenoh key expression, 0 if not (reason in zshim_last_error), < 0 on NULL. */
int zshim_keyexpr_check(const char *key);

/* ZSHIM_OK if this header's structs match the library's (sizes), else ZSHIM_E_ARG naming the
 * struct: call as zshim_abi_check(sizeof(zshim_session_options), sizeof(zshim_qos)). */
int zshim_abi_check(size_t session_options_size, size_t qos_size);

/* ---- Sessions ------------------------------------------------------------------------------ */

#define ZSHIM_SCOUTING_DEFAULT 0 /* off without a config file; the file's setting with one */
#define ZSHIM_SCOUTING_OFF 1
#define ZSHIM_SCOUTING_ON 2

/* How to open a session. A zero-initialised struct means zenoh defaults (peer mode), no
 * endpoints, multicast scouting off. A config file, when given, is the base; mode and endpoint
 * lists, when given, override it (the same rule as mas_protocol.zsession in Python). */
typedef struct zshim_session_options {
  const char *config_file;     /* Zenoh JSON5 config file path, or NULL */
  const char *mode;            /* "peer", "client", "router", or NULL to keep */
  const char *const *connect;  /* endpoints such as "tcp/127.0.0.1:7447" */
  size_t n_connect;            /* 0: keep the config's connect endpoints */
  const char *const *listen;   /* endpoints to listen on */
  size_t n_listen;             /* 0: keep the config's listen endpoints */
  int multicast_scouting;      /* ZSHIM_SCOUTING_* */
} zshim_session_options;

/* ZSHIM_OK if Zenoh accepts the JSON5 config file at path (nothing is opened), else
 * ZSHIM_E_CONFIG with the reason, as zshim_session_open would say it. */
int zshim_config_check(const char *path);

/* Opens a session (options may be NULL). On failure *out is NULL and the message says why:
 * "Zenoh config file not found: ...", "bad Zenoh config file ...: JSON error ...",
 * "invalid listen endpoint ...", "cannot open Zenoh session: ... Address already in use". */
int zshim_session_open(const zshim_session_options *options, zshim_session **out);

/* Undeclares the session's publishers, closes the session, then waits until no callback of
 * any of its entities is running (except on the calling thread) and frees the handle. Entity
 * handles become inert (puts return ZSHIM_E_CLOSED) but must still be undeclared to free them. */
int zshim_session_close(zshim_session *session);

/* Writes the session's Zenoh id as hex into buf (NUL-terminated); returns its length. */
int zshim_session_zid(const zshim_session *session, char *buf, size_t len);

/* ---- Quality of service (protocol/bus.md lists the QoS per key) ------------------------------ */

#define ZSHIM_RELIABLE 1 /* 0 = default = reliable */
#define ZSHIM_BEST_EFFORT 2
#define ZSHIM_CONGESTION_DROP 1 /* 0 = default = drop */
#define ZSHIM_CONGESTION_BLOCK 2
/* Priorities, zenoh's numbering (0 = default = DATA). */
#define ZSHIM_PRIORITY_REAL_TIME 1
#define ZSHIM_PRIORITY_INTERACTIVE_HIGH 2
#define ZSHIM_PRIORITY_INTERACTIVE_LOW 3
#define ZSHIM_PRIORITY_DATA_HIGH 4
#define ZSHIM_PRIORITY_DATA 5
#define ZSHIM_PRIORITY_DATA_LOW 6
#define ZSHIM_PRIORITY_BACKGROUND 7

/* Zero-initialised (or a NULL pointer) means zenoh's defaults for every field. */
typedef struct zshim_qos {
  int reliability;        /* 0, ZSHIM_RELIABLE, ZSHIM_BEST_EFFORT */
  int congestion_control; /* 0, ZSHIM_CONGESTION_DROP, ZSHIM_CONGESTION_BLOCK */
  int priority;           /* 0 or ZSHIM_PRIORITY_* (1..7) */
  int express;            /* nonzero: send at once, no batching */
} zshim_qos;

/* ---- Publish ---------------------------------------------------------------------------- */

int zshim_publisher_declare(const zshim_session *session, const char *key, const zshim_qos *qos,
                            zshim_publisher **out);
/* Hot path: publishes len bytes on the publisher's key. */
int zshim_publisher_put(const zshim_publisher *publisher, const uint8_t *data, size_t len);
/* 1 if some subscriber currently matches the publisher's key, 0 if none. */
int zshim_publisher_matching(const zshim_publisher *publisher);
int zshim_publisher_undeclare(zshim_publisher *publisher);

/* One-shot put without a publisher (qos may be NULL). */
int zshim_put(const zshim_session *session, const char *key, const uint8_t *data, size_t len,
              const zshim_qos *qos);

/* ---- Subscribe -------------------------------------------------------------------------- */

/* Called for each put sample (deletes are not delivered), on a zenoh thread. */
typedef void (*zshim_sample_cb)(void *ctx, const char *key, const uint8_t *data, size_t len);

int zshim_subscriber_declare(const zshim_session *session, const char *key, zshim_sample_cb cb,
                             void *ctx, zshim_subscriber **out);
/* Undeclares, then waits for in-flight callbacks on other threads; ctx may be freed after. */
int zshim_subscriber_undeclare(zshim_subscriber *subscriber);

/* ---- Queries ---------------------------------------------------------------------------- */

/* Called for each query, on a zenoh thread. key is the query's key expression, parameters the
 * selector's parameters ("" if none), payload NULL/0 if the query has none. The query pointer
 * is valid only during the callback: reply inside it. Returning ends the query for this
 * queryable. */
typedef void (*zshim_query_cb)(void *ctx, const zshim_query *query, const char *key,
                               const char *parameters, const uint8_t *payload, size_t len);

int zshim_queryable_declare(const zshim_session *session, const char *key, zshim_query_cb cb,
                            void *ctx, zshim_queryable **out);
/* Replies with bytes on key (NULL: the query's key expression; must intersect it). */
int zshim_query_reply(const zshim_query *query, const char *key, const uint8_t *data, size_t len);
/* Replies with an error payload; the querier's callback sees is_error = 1. */
int zshim_query_reply_err(const zshim_query *query, const uint8_t *data, size_t len);
/* Undeclares, then waits for in-flight callbacks on other threads; ctx may be freed after. */
int zshim_queryable_undeclare(zshim_queryable *queryable);

/* Called for each reply to a get, on the thread that called zshim_get. For error replies key is
 * "" and is_error is 1. */
typedef void (*zshim_reply_cb)(void *ctx, const char *key, const uint8_t *data, size_t len,
                               int is_error);

/* Sends a query on selector ("key" or "key?params") with an optional payload and blocks until
 * every matching queryable has answered or timeout_ms passed (0: the session's default, 10 s
 * unless the config says otherwise). Returns the number of replies delivered (0 if nobody
 * answered) or a negative code. */
int zshim_get(const zshim_session *session, const char *selector, const uint8_t *payload,
              size_t len, uint32_t timeout_ms, zshim_reply_cb cb, void *ctx);

#ifdef __cplusplus
}
#endif

#endif /* AGENT_HOST_BUS_ZENOH_SHIM_H */
