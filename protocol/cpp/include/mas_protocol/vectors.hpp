// Reader of the golden vector files (protocol/vectors/README.md), shared by every C++ codec
// test: one vector per line, `name | message | bytes | fields`.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace mas::vectors {

// A malformed vector file; what() starts with "file:line: ".
class FormatError : public std::runtime_error {
 public:
  FormatError(const std::string& file, int line, const std::string& message);
  const std::string file;
  const int line;
};

// A field value: integer, float, string (quoted or a bare word) or list of integers.
using Value = std::variant<std::int64_t, double, std::string, std::vector<std::int64_t>>;

struct Vector {
  std::string name;
  std::string message;
  std::vector<std::uint8_t> bytes;
  std::map<std::string, Value> fields;
  std::string file;
  int line = 0;

  bool has(const std::string& key) const { return fields.count(key) != 0; }
  // Typed accessors; throw std::out_of_range (missing) or std::invalid_argument (wrong type).
  // as_float accepts an integer value; as_ints accepts a single integer as a one-element list.
  std::int64_t as_int(const std::string& key) const;
  double as_float(const std::string& key) const;
  const std::string& as_string(const std::string& key) const;
  std::vector<std::int64_t> as_ints(const std::string& key) const;
  // The reason this malformed vector must be rejected with, if it is one.
  std::optional<std::string> reject() const;
  // "file:line: name", for test failure messages.
  std::string where() const;
};

// Parsers of the pieces of a line; throw std::invalid_argument with a plain message.
std::vector<std::uint8_t> parse_bytes(const std::string& text);
Value parse_value(const std::string& text);
std::map<std::string, Value> parse_fields(const std::string& text);

// All vectors of a text / a file; FormatError names file:line of the first problem.
std::vector<Vector> parse_text(const std::string& text, const std::string& file = "<string>");
std::vector<Vector> load_file(const std::string& path);

// The vectors directory: $MAS_VECTORS_DIR, else the one compiled in (the source tree's
// protocol/vectors). Throws std::runtime_error when neither exists.
std::string vectors_dir();
// load_file(vectors_dir() + "/" + filename), e.g. load_named("serial.vec").
std::vector<Vector> load_named(const std::string& filename);

}  // namespace mas::vectors
