// A Zenoh session (move-only; closed on destruction) opened from a Zenoh JSON5 config file or
// from mode + endpoints, with multicast scouting off unless asked (protocol/bus.md). It makes
// publishers, subscribers and queryables, and runs queries. Construction and declarations
// throw agent::bus::Error with the shim's message; put() returns codes. Any thread may use a
// Session and its entities at once, except close()/destruction, which must not race other
// calls on the same Session. Entities may outlive their Session (they become inert). Do not
// call get() from inside a subscriber or queryable callback (it would block a zenoh thread).
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "agent_host/bus/bytes.hpp"
#include "agent_host/bus/error.hpp"
#include "agent_host/bus/publisher.hpp"
#include "agent_host/bus/qos.hpp"
#include "agent_host/bus/queryable.hpp"
#include "agent_host/bus/subscriber.hpp"
#include "agent_host/bus/zenoh_shim.h"

namespace agent::bus {

enum class Scouting { Default = ZSHIM_SCOUTING_DEFAULT, Off = ZSHIM_SCOUTING_OFF, On = ZSHIM_SCOUTING_ON };

struct SessionOptions {
  std::string config_file;           // Zenoh JSON5 config; empty: zenoh defaults
  std::string mode;                  // "peer", "client", "router"; empty: keep
  std::vector<std::string> connect;  // e.g. "tcp/127.0.0.1:7447"; empty: keep the config's
  std::vector<std::string> listen;
  Scouting multicast_scouting = Scouting::Default;  // Default: off unless the file enables it
};

class Session {
 public:
  explicit Session(const SessionOptions& options);
  static Session from_config_file(const std::string& path);
  // Throws Error unless Zenoh accepts the config file at path (missing, bad JSON5, unknown
  // key); opens nothing, so a program can refuse a bad file before it starts anything.
  static void check_config_file(const std::string& path);
  // The one-machine default of bus.md: a client (or peer) connecting to the rendezvous endpoint.
  static Session connect_to(const std::string& endpoint, const std::string& mode = "client");
  // The rendezvous side: a peer listening on endpoint.
  static Session listen_on(const std::string& endpoint);

  Session(Session&& other) noexcept;
  Session& operator=(Session&& other) noexcept;
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  ~Session();

  Publisher declare_publisher(const std::string& key, const Qos& qos = {});
  Subscriber declare_subscriber(const std::string& key, SampleHandler handler);
  Queryable declare_queryable(const std::string& key, QueryHandler handler);

  // One-shot put; ZSHIM_OK or a negative code (message in last_error()).
  int put(const std::string& key, Bytes payload, const Qos& qos = {}) const noexcept;

  // Query on selector ("key" or "key?params"); waits for all replies or the timeout (<= 0: the
  // config's default, 10 s). Throws Error on a bad selector or closed session.
  std::vector<Reply> get(const std::string& selector,
                         std::chrono::milliseconds timeout = std::chrono::milliseconds(2000),
                         Bytes payload = {}) const;
  // Same, delivering each reply to handler on this thread; returns the number of replies.
  int get(const std::string& selector, const ReplyHandler& handler,
          std::chrono::milliseconds timeout = std::chrono::milliseconds(2000),
          Bytes payload = {}) const;

  std::string zid() const;
  bool is_open() const noexcept { return handle_ != nullptr; }
  // Closes now; existing entities become inert (safe to destroy later). Idempotent.
  void close() noexcept;

 private:
  const zshim_session* checked() const;
  zshim_session* handle_ = nullptr;
};

}  // namespace agent::bus
