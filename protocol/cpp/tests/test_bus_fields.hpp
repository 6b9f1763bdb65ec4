// Test helper: the field view of a decoded bus message that bus.vec's field names refer to
// (the file's header lists the derived ones), and the comparison with a vector's fields.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "mas_protocol/bus.hpp"
#include "mas_protocol/vectors.hpp"

namespace mas::bus::testing {

struct Got {
  enum Type { Int, F32, F64, Str, Ints } type = Int;
  std::int64_t i = 0;
  double d = 0;
  std::string s;
  std::vector<std::int64_t> list;
};

std::map<std::string, Got> fields_of(const Message& m);

// "key: want .., got .." for every listed field the message does not match.
std::vector<std::string> mismatches(const mas::vectors::Vector& v, const Message& m);

}  // namespace mas::bus::testing
