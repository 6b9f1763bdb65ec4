// Session: opening from options, declaring entities with C trampolines that call the C++
// handlers (and never let an exception reach the shim), puts and queries.
#include "agent_host/bus/session.hpp"

#include <algorithm>
#include <cstdint>
#include <memory>
#include <utility>

namespace agent::bus {
namespace {

void on_sample(void* ctx, const char* key, const std::uint8_t* data, std::size_t len) noexcept {
  auto* st = static_cast<Subscriber::State*>(ctx);
  try {
    st->handler(Sample{key, Bytes(data, len)});
  } catch (...) {
    st->errors.fetch_add(1, std::memory_order_relaxed);
  }
}

void on_query(void* ctx, const zshim_query* q, const char* key, const char* params,
              const std::uint8_t* payload, std::size_t len) noexcept {
  auto* st = static_cast<Queryable::State*>(ctx);
  try {
    st->handler(Query(q, key, params, Bytes(payload, len)));
  } catch (...) {
    st->errors.fetch_add(1, std::memory_order_relaxed);
  }
}

// Context of one get: the handler, and the first exception it threw (rethrown after the get).
struct GetCtx {
  const ReplyHandler* handler;
  std::exception_ptr error;
};

void on_reply(void* ctx, const char* key, const std::uint8_t* data, std::size_t len, int is_error) noexcept {
  auto* g = static_cast<GetCtx*>(ctx);
  if (g->error) return;
  try {
    (*g->handler)(key, Bytes(data, len), is_error != 0);
  } catch (...) {
    g->error = std::current_exception();
  }
}

// "Zenoh session (client, connect tcp/127.0.0.1:7447)": names what failed to open.
std::string describe(const SessionOptions& o) {
  std::string d = "Zenoh session (";
  d += o.mode.empty() ? "default mode" : o.mode;
  if (!o.config_file.empty()) d += ", config " + o.config_file;
  for (const auto& e : o.listen) d += ", listen " + e;
  for (const auto& e : o.connect) d += ", connect " + e;
  return d + ")";
}

std::vector<const char*> c_strings(const std::vector<std::string>& v) {
  std::vector<const char*> out;
  out.reserve(v.size());
  for (const auto& s : v) out.push_back(s.c_str());
  return out;
}

}  // namespace

Session::Session(const SessionOptions& o) {
  check(zshim_abi_check(sizeof(zshim_session_options), sizeof(zshim_qos)), "zenoh shim ABI");
  const auto connect = c_strings(o.connect);
  const auto listen = c_strings(o.listen);
  zshim_session_options c{};
  c.config_file = o.config_file.empty() ? nullptr : o.config_file.c_str();
  c.mode = o.mode.empty() ? nullptr : o.mode.c_str();
  c.connect = connect.data();
  c.n_connect = connect.size();
  c.listen = listen.data();
  c.n_listen = listen.size();
  c.multicast_scouting = static_cast<int>(o.multicast_scouting);
  check(zshim_session_open(&c, &handle_), describe(o).c_str());
}

Session Session::from_config_file(const std::string& path) {
  SessionOptions o;
  o.config_file = path;
  return Session(o);
}

void Session::check_config_file(const std::string& path) {
  check(zshim_config_check(path.c_str()), "Zenoh config");
}

Session Session::connect_to(const std::string& endpoint, const std::string& mode) {
  SessionOptions o;
  o.mode = mode;
  o.connect = {endpoint};
  return Session(o);
}

Session Session::listen_on(const std::string& endpoint) {
  SessionOptions o;
  o.mode = "peer";
  o.listen = {endpoint};
  return Session(o);
}

Session::Session(Session&& other) noexcept : handle_(std::exchange(other.handle_, nullptr)) {}

Session& Session::operator=(Session&& other) noexcept {
  if (this != &other) {
    close();
    handle_ = std::exchange(other.handle_, nullptr);
  }
  return *this;
}

Session::~Session() { close(); }

void Session::close() noexcept {
  if (handle_) zshim_session_close(std::exchange(handle_, nullptr));
}

const zshim_session* Session::checked() const {
  if (!handle_) throw Error(ZSHIM_E_CLOSED, "Zenoh session is closed");
  return handle_;
}

Publisher Session::declare_publisher(const std::string& key, const Qos& qos) {
  const zshim_qos q = qos.to_c();
  zshim_publisher* h = nullptr;
  check(zshim_publisher_declare(checked(), key.c_str(), &q, &h), ("declaring publisher on '" + key + "'").c_str());
  return Publisher(h, key);
}

Subscriber Session::declare_subscriber(const std::string& key, SampleHandler handler) {
  if (!handler) throw Error(ZSHIM_E_NULL, "declaring subscriber on '" + key + "': empty handler");
  auto state = std::make_unique<Subscriber::State>();
  state->handler = std::move(handler);
  zshim_subscriber* h = nullptr;
  check(zshim_subscriber_declare(checked(), key.c_str(), on_sample, state.get(), &h),
        ("declaring subscriber on '" + key + "'").c_str());
  return Subscriber(h, std::move(state), key);
}

Queryable Session::declare_queryable(const std::string& key, QueryHandler handler) {
  if (!handler) throw Error(ZSHIM_E_NULL, "declaring queryable on '" + key + "': empty handler");
  auto state = std::make_unique<Queryable::State>();
  state->handler = std::move(handler);
  zshim_queryable* h = nullptr;
  check(zshim_queryable_declare(checked(), key.c_str(), on_query, state.get(), &h),
        ("declaring queryable on '" + key + "'").c_str());
  return Queryable(h, std::move(state), key);
}

int Session::put(const std::string& key, Bytes payload, const Qos& qos) const noexcept {
  const zshim_qos q = qos.to_c();
  return zshim_put(handle_, key.c_str(), payload.data, payload.size, &q);
}

int Session::get(const std::string& selector, const ReplyHandler& handler, std::chrono::milliseconds timeout,
                 Bytes payload) const {
  GetCtx ctx{&handler, nullptr};
  const auto ms = static_cast<std::uint32_t>(std::clamp<long long>(timeout.count(), 0, UINT32_MAX));
  const int n = zshim_get(checked(), selector.c_str(), payload.data, payload.size, ms, on_reply, &ctx);
  if (ctx.error) std::rethrow_exception(ctx.error);
  return check(n, ("query on '" + selector + "'").c_str());
}

std::vector<Reply> Session::get(const std::string& selector, std::chrono::milliseconds timeout,
                                Bytes payload) const {
  std::vector<Reply> out;
  const ReplyHandler collect = [&out](std::string_view key, Bytes data, bool is_error) {
    out.push_back(Reply{std::string(key), data.to_vector(), is_error});
  };
  get(selector, collect, timeout, payload);
  return out;
}

std::string Session::zid() const {
  char buf[64];
  check(zshim_session_zid(checked(), buf, sizeof buf), "reading session id");
  return buf;
}

}  // namespace agent::bus
