// Query: replies from inside a queryable's callback.
#include "agent_host/bus/queryable.hpp"

namespace agent::bus {

int Query::reply(Bytes data) const noexcept { return zshim_query_reply(q_, nullptr, data.data, data.size); }

int Query::reply(const std::string& reply_key, Bytes data) const noexcept {
  return zshim_query_reply(q_, reply_key.c_str(), data.data, data.size);
}

int Query::reply_error(Bytes data) const noexcept { return zshim_query_reply_err(q_, data.data, data.size); }

}  // namespace agent::bus
