// Reader of the golden vector files (protocol/vectors/README.md); mirrors
// protocol/python/mas_protocol/vectors.py so both languages accept the same files.
#include "mas_protocol/vectors.hpp"

#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <sys/stat.h>

namespace mas::vectors {
namespace {

constexpr long long kMaxRun = 1LL << 26;  // one `hh*N` run; a typo must not ask for gigabytes

bool is_hex(char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); }
int hex_val(char c) { return c <= '9' ? c - '0' : c - 'a' + 10; }
bool is_digit(char c) { return c >= '0' && c <= '9'; }

bool is_int(const std::string& s) {
  size_t i = (!s.empty() && s[0] == '-') ? 1 : 0;
  if (i >= s.size()) return false;
  for (; i < s.size(); ++i)
    if (!is_digit(s[i])) return false;
  return true;
}

// Decimal float as the Python reader accepts it: digits with a '.', and/or an exponent; inf; nan.
bool is_float(const std::string& s) {
  size_t i = (!s.empty() && s[0] == '-') ? 1 : 0;
  std::string rest = s.substr(i);
  if (rest == "inf" || rest == "nan") return true;
  size_t digits = 0, j = i;
  while (j < s.size() && is_digit(s[j])) ++j, ++digits;
  bool dot = false, exp = false;
  if (j < s.size() && s[j] == '.') {
    dot = true;
    ++j;
    while (j < s.size() && is_digit(s[j])) ++j, ++digits;
  }
  if (digits == 0) return false;
  if (j < s.size() && (s[j] == 'e' || s[j] == 'E')) {
    exp = true;
    ++j;
    if (j < s.size() && (s[j] == '+' || s[j] == '-')) ++j;
    size_t ed = 0;
    while (j < s.size() && is_digit(s[j])) ++j, ++ed;
    if (ed == 0) return false;
  }
  return j == s.size() && (dot || exp);
}

bool is_int_list(const std::string& s) {
  if (s.find(',') == std::string::npos) return false;
  std::stringstream ss(s);
  std::string item;
  size_t n = 0;
  while (std::getline(ss, item, ',')) {
    if (!is_int(item)) return false;
    ++n;
  }
  return s.back() != ',' && n >= 2;
}

bool is_word(const std::string& s) {
  if (s.empty() || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  return true;
}

bool is_key(const std::string& s) {
  if (s.empty() || !((s[0] >= 'a' && s[0] <= 'z') || s[0] == '_')) return false;
  for (char c : s)
    if (!((c >= 'a' && c <= 'z') || is_digit(c) || c == '_')) return false;
  return true;
}

bool is_name(const std::string& s, bool dots) {
  if (s.empty()) return false;
  for (size_t i = 0; i < s.size(); ++i) {
    char c = s[i];
    bool ok = (c >= 'a' && c <= 'z') || is_digit(c) || c == '_';
    if (dots && c == '.') ok = i > 0 && i + 1 < s.size() && s[i - 1] != '.';
    if (!ok) return false;
  }
  return true;
}

// Quoted string at text[start] == '"'; sets `end` to the index after the closing quote.
std::string scan_string(const std::string& text, size_t start, size_t& end) {
  std::string out;
  size_t i = start + 1;
  while (i < text.size()) {
    char c = text[i];
    if (c == '\\') {
      if (i + 1 >= text.size() || (text[i + 1] != '"' && text[i + 1] != '\\'))
        throw std::invalid_argument("bad escape in string (only \\\" and \\\\)");
      out.push_back(text[i + 1]);
      i += 2;
    } else if (c == '"') {
      end = i + 1;
      return out;
    } else {
      out.push_back(c);
      ++i;
    }
  }
  throw std::invalid_argument("unterminated string");
}

std::vector<std::string> split_bar(const std::string& line) {
  std::vector<std::string> parts;
  size_t pos = 0;
  while (parts.size() < 3) {
    size_t bar = line.find(" | ", pos);
    if (bar == std::string::npos) break;
    parts.push_back(line.substr(pos, bar - pos));
    pos = bar + 3;
  }
  parts.push_back(line.substr(pos));
  return parts;
}

std::string rstrip(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.pop_back();
  return s;
}

const Value& get(const Vector& v, const std::string& key) {
  auto it = v.fields.find(key);
  if (it == v.fields.end()) throw std::out_of_range(v.where() + ": no field " + key);
  return it->second;
}

}  // namespace

FormatError::FormatError(const std::string& f, int l, const std::string& message)
    : std::runtime_error(f + ":" + std::to_string(l) + ": " + message), file(f), line(l) {}

std::vector<std::uint8_t> parse_bytes(const std::string& text) {
  std::vector<std::uint8_t> out;
  std::stringstream ss(text);
  std::string tok;
  while (ss >> tok) {
    bool ok = tok.size() >= 2 && is_hex(tok[0]) && is_hex(tok[1]);
    long long count = 1;
    if (ok && tok.size() > 2) {
      ok = tok[2] == '*' && tok.size() > 3;
      for (size_t i = 3; ok && i < tok.size(); ++i) ok = is_digit(tok[i]);
      if (ok) {
        if (tok.size() > 12) throw std::invalid_argument("bad run length in '" + tok + "'");
        count = std::stoll(tok.substr(3));
        if (count < 1 || count > kMaxRun)
          throw std::invalid_argument("bad run length in '" + tok + "'");
      }
    }
    if (!ok)
      throw std::invalid_argument("bad byte token '" + tok +
                                  "' (want two lower-case hex digits or hh*N)");
    out.insert(out.end(), static_cast<size_t>(count),
               static_cast<std::uint8_t>(hex_val(tok[0]) * 16 + hex_val(tok[1])));
  }
  return out;
}

Value parse_value(const std::string& text) {
  if (!text.empty() && text[0] == '"') {
    size_t end = 0;
    std::string s = scan_string(text, 0, end);
    if (end != text.size()) throw std::invalid_argument("junk after string: " + text.substr(end));
    return s;
  }
  if (is_int(text)) {
    errno = 0;
    long long v = std::strtoll(text.c_str(), nullptr, 10);
    if (errno == ERANGE) throw std::invalid_argument("integer out of range: " + text);
    return static_cast<std::int64_t>(v);
  }
  if (is_float(text)) return std::strtod(text.c_str(), nullptr);
  if (is_int_list(text)) {
    std::vector<std::int64_t> list;
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, ',')) list.push_back(std::stoll(item));
    return list;
  }
  if (is_word(text)) return text;
  throw std::invalid_argument("bad value '" + text +
                              "' (want int, float, \"string\", word or int,int,...)");
}

std::map<std::string, Value> parse_fields(const std::string& text) {
  std::map<std::string, Value> fields;
  size_t i = 0, n = text.size();
  while (i < n) {
    if (text[i] == ' ') {
      ++i;
      continue;
    }
    size_t eq = text.find('=', i);
    if (eq == std::string::npos) throw std::invalid_argument("field without '=': " + text.substr(i));
    std::string key = text.substr(i, eq - i);
    if (!is_key(key)) throw std::invalid_argument("bad field key '" + key + "'");
    if (fields.count(key)) throw std::invalid_argument("duplicate field '" + key + "'");
    Value value;
    if (eq + 1 < n && text[eq + 1] == '"') {
      value = scan_string(text, eq + 1, i);
      if (i < n && text[i] != ' ')
        throw std::invalid_argument("junk after string of field '" + key + "'");
    } else {
      size_t end = text.find(' ', eq + 1);
      if (end == std::string::npos) end = n;
      std::string raw = text.substr(eq + 1, end - eq - 1);
      if (raw.empty()) throw std::invalid_argument("empty value of field '" + key + "'");
      value = parse_value(raw);
      i = end;
    }
    fields.emplace(key, std::move(value));
  }
  return fields;
}

std::vector<Vector> parse_text(const std::string& text, const std::string& file) {
  std::vector<Vector> out;
  std::map<std::string, int> seen;
  std::stringstream ss(text);
  std::string line;
  int lineno = 0;
  while (std::getline(ss, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    try {
      std::vector<std::string> parts = split_bar(line);
      if (parts.size() == 3 && parts[2].size() >= 2 &&
          parts[2].compare(parts[2].size() - 2, 2, " |") == 0) {
        parts[2].resize(parts[2].size() - 2);
        parts.push_back("");
      } else if (parts.size() == 4 && rstrip(parts[3]) == "|") {
        parts[3].clear();
      }
      if (parts.size() != 4)
        throw std::invalid_argument("want four fields `name | message | bytes | fields`");
      Vector v;
      v.name = parts[0];
      v.message = parts[1];
      v.file = file;
      v.line = lineno;
      if (!is_name(v.name, false))
        throw std::invalid_argument("bad vector name '" + v.name + "' (want [a-z0-9_]+)");
      if (!is_name(v.message, true))
        throw std::invalid_argument("bad message type '" + v.message + "'");
      v.bytes = parse_bytes(parts[2]);
      v.fields = parse_fields(rstrip(parts[3]));
      auto it = seen.find(v.name);
      if (it != seen.end())
        throw std::invalid_argument("duplicate vector name '" + v.name + "' (first on line " +
                                    std::to_string(it->second) + ")");
      seen[v.name] = lineno;
      out.push_back(std::move(v));
    } catch (const std::invalid_argument& e) {
      throw FormatError(file, lineno, e.what());
    } catch (const std::out_of_range& e) {
      throw FormatError(file, lineno, std::string("number out of range: ") + e.what());
    }
  }
  return out;
}

std::vector<Vector> load_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open vector file " + path);
  std::stringstream buf;
  buf << in.rdbuf();
  return parse_text(buf.str(), path);
}

std::string vectors_dir() {
  auto is_dir = [](const std::string& p) {
    struct stat st {};
    return !p.empty() && stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
  };
  const char* env = std::getenv("MAS_VECTORS_DIR");
  std::string dir = (env && *env) ? env : "";
#ifdef MAS_VECTORS_DIR_DEFAULT
  if (dir.empty()) dir = MAS_VECTORS_DIR_DEFAULT;
#endif
  if (!is_dir(dir))
    throw std::runtime_error("vectors directory not found: '" + dir + "' (set MAS_VECTORS_DIR)");
  return dir;
}

std::vector<Vector> load_named(const std::string& filename) {
  return load_file(vectors_dir() + "/" + filename);
}

std::int64_t Vector::as_int(const std::string& key) const {
  const Value& v = get(*this, key);
  if (auto p = std::get_if<std::int64_t>(&v)) return *p;
  throw std::invalid_argument(where() + ": field " + key + " is not an integer");
}

double Vector::as_float(const std::string& key) const {
  const Value& v = get(*this, key);
  if (auto p = std::get_if<double>(&v)) return *p;
  if (auto p = std::get_if<std::int64_t>(&v)) return static_cast<double>(*p);
  throw std::invalid_argument(where() + ": field " + key + " is not a number");
}

const std::string& Vector::as_string(const std::string& key) const {
  const Value& v = get(*this, key);
  if (auto p = std::get_if<std::string>(&v)) return *p;
  throw std::invalid_argument(where() + ": field " + key + " is not a string");
}

std::vector<std::int64_t> Vector::as_ints(const std::string& key) const {
  const Value& v = get(*this, key);
  if (auto p = std::get_if<std::vector<std::int64_t>>(&v)) return *p;
  if (auto p = std::get_if<std::int64_t>(&v)) return {*p};
  throw std::invalid_argument(where() + ": field " + key + " is not an integer list");
}

std::optional<std::string> Vector::reject() const {
  auto it = fields.find("reject");
  if (it == fields.end()) return std::nullopt;
  if (auto p = std::get_if<std::string>(&it->second)) return *p;
  if (auto p = std::get_if<std::int64_t>(&it->second)) return std::to_string(*p);
  return std::string("?");
}

std::string Vector::where() const { return file + ":" + std::to_string(line) + ": " + name; }

}  // namespace mas::vectors
