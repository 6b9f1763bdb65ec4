// A borrowed, read-only byte range (C++17 has no std::span): what the bus publishes and what
// callbacks receive. It never owns memory; copy with to_vector() to keep the bytes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace agent::bus {

struct Bytes {
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;

  Bytes() = default;
  Bytes(const void* p, std::size_t n) : data(static_cast<const std::uint8_t*>(p)), size(n) {}
  Bytes(const std::vector<std::uint8_t>& v) : data(v.data()), size(v.size()) {}  // NOLINT: implicit by design
  Bytes(const std::string& s) : Bytes(std::string_view(s)) {}  // NOLINT
  Bytes(std::string_view s) : data(reinterpret_cast<const std::uint8_t*>(s.data())), size(s.size()) {}  // NOLINT

  std::vector<std::uint8_t> to_vector() const {
    return data ? std::vector<std::uint8_t>(data, data + size) : std::vector<std::uint8_t>{};
  }
};

}  // namespace agent::bus
