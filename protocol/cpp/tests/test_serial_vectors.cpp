// Golden serial vectors (protocol/vectors/serial.vec): every request and reply decodes to the
// listed fields and re-encodes byte for byte, every reject= vector is refused with its reason,
// and an altered vector is caught.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "mas_protocol/serial.hpp"
#include "mas_protocol/serial_stream.hpp"
#include "mas_protocol/vectors.hpp"

using namespace mas::serial;
using mas::vectors::Vector;
using mas::serial::stream::Packet;

namespace {

using Problems = std::vector<std::string>;

std::string tokens(const Bytes& b) {  // CR/LF/NUL bytes as the vector file's tokens
  std::string s;
  for (uint8_t c : b) s += c == '\r' ? "cr" : c == '\n' ? "lf" : c == 0 ? "nul" : "?";
  return s;
}

std::string join_letters(const BinRequest& r, bool getters_only) {
  std::string s;
  for (const auto& c : r.commands) {
    if (getters_only && bin_reply_bytes(c.letter, {0, 6}) == 0 && c.letter != 'I') continue;
    if (!s.empty()) s += ',';
    s += c.letter;
  }
  return s;
}

template <class A, class B>
void same(Problems& p, const std::string& what, const A& got, const B& want) {
  if (!(static_cast<int64_t>(got) == static_cast<int64_t>(want)))
    p.push_back(what + ": got " + std::to_string(got) + ", want " + std::to_string(want));
}

template <class Seq>
void same_list(Problems& p, const Vector& v, const std::string& key, const Seq& got) {
  if (!v.has(key)) return;
  const auto want = v.as_ints(key);
  std::vector<int64_t> g(got.begin(), got.end());
  if (g != want) p.push_back(key + " differs");
}

void check_ascii_req(const Vector& v, Problems& p) {
  auto r = decode_ascii_request(v.bytes.data(), v.bytes.size());
  if (auto why = v.reject()) {
    if (r) p.push_back("accepted a reject vector");
    else if (r.error().reason != *why) p.push_back("rejected as " + r.error().reason + ", want " + *why);
    return;
  }
  if (!r) return p.push_back("rejected: " + r.error().reason + " " + r.error().detail);
  if (r->text != v.as_string("text")) p.push_back("text '" + r->text + "'");
  if (tokens(r->term) != v.as_string("term")) p.push_back("term " + tokens(r->term));
  if (tokens(r->lead) != (v.has("lead") ? v.as_string("lead") : "")) p.push_back("lead " + tokens(r->lead));
  if (r->cmd.name() != v.as_string("cmd")) p.push_back("cmd " + r->cmd.name());
  if (r->cmd.args != std::vector<int32_t>()) same_list(p, v, "args", r->cmd.args);
  else if (v.has("args")) p.push_back("args missing");
  if (encode(r.value()) != v.bytes) p.push_back("re-encoding differs");
  // Canonical requests are also what the client's command encoder sends.
  const Bytes canonical = encode(r->cmd);
  if (r->lead.empty() && tokens(r->term) == "cr" &&
      v.as_string("text") == std::string(canonical.begin(), canonical.end() - 1) && canonical != v.bytes)
    p.push_back("command encoder differs");
}

void check_ascii_reply(const Vector& v, Problems& p) {
  auto r = decode_ascii_reply(v.bytes.data(), v.bytes.size());
  if (auto why = v.reject()) {
    if (r) p.push_back("accepted a reject vector");
    else if (r.error().reason != *why) p.push_back("rejected as " + r.error().reason + ", want " + *why);
    return;
  }
  if (!r) return p.push_back("rejected: " + r.error().reason + " " + r.error().detail);
  same(p, "lines", r->lines.size(), v.as_int("lines"));
  for (std::size_t i = 0; i < r->lines.size(); ++i) {
    const std::string key = "line" + std::to_string(i + 1);
    if (v.has(key) && r->lines[i] != v.as_string(key)) p.push_back(key + " '" + r->lines[i] + "'");
  }
  if (r->letter != v.as_string("letter")) p.push_back("letter '" + r->letter + "'");
  if (v.has("values") || !r->values.empty()) same_list(p, v, "values", r->values);
  if (encode(r.value()) != v.bytes) p.push_back("re-encoding differs");
}

void check_bin_req(const Vector& v, Problems& p) {
  auto r = decode_bin_request(v.bytes);
  if (auto why = v.reject()) {
    if (r) p.push_back("accepted a reject vector");
    else if (r.error().reason != *why) p.push_back("rejected as " + r.error().reason + ", want " + *why);
    return;
  }
  if (!r) return p.push_back("rejected: " + r.error().reason + " " + r.error().detail);
  if (join_letters(r.value(), false) != v.as_string("cmds")) p.push_back("cmds " + join_letters(r.value(), false));
  same(p, "terminated", r->terminated ? 1 : 0, v.as_int("terminated"));
  std::map<char, std::vector<int64_t>> args;
  for (const auto& c : r->commands) {
    auto& a = args[c.letter];
    if (c.letter == 'D' || c.letter == 'P')
      for (int k = 0; k < 4; k += 2) a.push_back(static_cast<int16_t>(c.args[k] | (c.args[k + 1] << 8)));
    else if (c.letter == 'x') a.push_back(c.args[0] | (c.args[1] << 8));
    else a.insert(a.end(), c.args.begin(), c.args.end());
  }
  for (char l : {'D', 'L', 'P', 'W', 'x', 's'}) {
    const std::string key = std::string("args_") + static_cast<char>(std::tolower(l));
    if (v.has(key) != (args.count(l) != 0)) p.push_back(key + " presence differs");
    else if (v.has(key)) same_list(p, v, key, args[l]);
  }
  if (encode(r.value()) != v.bytes) p.push_back("re-encoding differs");
}

void check_bin_reply(const Vector& v, Problems& p) {
  BinRequest req;
  const std::string cmds = v.as_string("cmds");
  for (std::size_t i = 0; i < cmds.size(); i += 2) req.get(cmds[i]);
  auto r = decode_bin_reply(req, v.bytes.data(), v.bytes.size(), ReplyShape{0, 6});
  if (auto why = v.reject()) {
    if (r) p.push_back("accepted a reject vector");
    else if (r.error().reason != *why) p.push_back("rejected as " + r.error().reason + ", want " + *why);
    return;
  }
  if (!r) return p.push_back("rejected: " + r.error().reason + " " + r.error().detail);
  if (r->prox) same_list(p, v, "prox", *r->prox);
  if (r->ambient) same_list(p, v, "ambient", *r->ambient);
  if (r->steps) same_list(p, v, "steps", *r->steps);
  if (r->speeds) same_list(p, v, "speeds", *r->speeds);
  if (r->acc) same_list(p, v, "acc", *r->acc);
  if (r->mic) same_list(p, v, "mic", *r->mic);
  if (r->floor) same_list(p, v, "floor", *r->floor);
  if (r->watchdog) same_list(p, v, "watchdog", std::vector<int64_t>{r->watchdog->timeout_ms, r->watchdog->trips});
  if (r->acc_spheric) {
    const char* names[] = {"acceleration", "orientation", "inclination"};
    for (int k = 0; k < 3; ++k)
      if (v.has(names[k]) && (*r->acc_spheric)[k] != static_cast<float>(v.as_float(names[k])))
        p.push_back(std::string(names[k]) + " differs");
  }
  if (const auto& img = r->image) {
    same(p, "mode", img->mode, v.as_int("mode"));
    same(p, "width", img->width, v.as_int("width"));
    same(p, "height", img->height, v.as_int("height"));
    same(p, "size", img->pixels.size(), v.as_int("size"));
    const std::size_t bpp = img->mode == 1 ? 2 : 1;
    for (std::size_t k = 0; k < 2; ++k) {
      const std::string key = "pixel" + std::to_string(k);
      if (!v.has(key)) continue;
      const auto* px = img->pixels.data() + k * bpp;
      same(p, key, bpp == 2 ? (px[0] << 8) | px[1] : px[0], v.as_int(key));  // big-endian RGB565
    }
  }
  auto again = encode_bin_reply(req, r.value());
  if (!again || again.value() != v.bytes) p.push_back("re-encoding differs");
}

void check_stream_pkt(const Vector& v, Problems& p) {
  namespace st = mas::serial::stream;
  auto r = st::decode_packet(v.bytes.data(), v.bytes.size());
  if (auto why = v.reject()) {
    if (r) p.push_back("accepted a reject vector");
    else if (r.error().reason != *why) p.push_back("rejected as " + r.error().reason + ", want " + *why);
    return;
  }
  if (!r) return p.push_back("rejected: " + r.error().reason + " " + r.error().detail);
  if (st::to_string(r->type) != v.as_string("type")) p.push_back(std::string("type ") + st::to_string(r->type));
  same(p, "seq", r->seq, v.as_int("seq"));
  same(p, "len", r->payload.size(), v.as_int("len"));
  Bytes again;
  switch (r->type) {
    case st::Type::Sensors: {
      const auto s = st::sensors(r.value());
      if (s.prox) same_list(p, v, "prox", *s.prox);
      if (s.steps) same_list(p, v, "steps", *s.steps);
      if (v.has("prox") != s.prox.has_value() || v.has("steps") != s.steps.has_value()) p.push_back("fields present differ");
      again = st::encode(st::encode_sensors(r->seq, s));
      break;
    }
    case st::Type::Info: {
      const auto i = st::info(r.value());
      same(p, "version", i.version, v.as_int("version"));
      same(p, "rate", i.rate, v.as_int("rate"));
      same(p, "flags", i.flags, v.as_int("flags"));
      same(p, "mode", i.mode, v.as_int("mode"));
      same(p, "width", i.width, v.as_int("width"));
      same(p, "height", i.height, v.as_int("height"));
      same(p, "frame_bytes", i.frame_bytes, v.as_int("frame_bytes"));
      same(p, "orientation", i.orientation, v.as_int("orientation"));
      if (v.has("budget") != i.budget.has_value()) p.push_back("budget presence differs");
      else if (i.budget) same(p, "budget", *i.budget, v.as_int("budget"));
      again = st::encode(st::encode_info(r->seq, i));
      break;
    }
    case st::Type::Image:
      same(p, "offset", r->payload[0] | (r->payload[1] << 8), v.as_int("offset"));
      same(p, "data_len", r->payload.size() - 2, v.as_int("data_len"));
      same(p, "byte0", r->payload[2], v.as_int("byte0"));
      again = st::encode(r.value());
      break;
    case st::Type::Reply: {
      same(p, "data_len", r->payload.size(), v.as_int("data_len"));
      const std::string text(r->payload.begin(), r->payload.end());
      if (v.has("line1") && text.substr(0, text.find("\r\n")) != v.as_string("line1")) p.push_back("line1 differs");
      again = st::encode(r.value());
      break;
    }
  }
  if (again != v.bytes) p.push_back("re-encoding differs");
}

void check_stream(const Vector& v, Problems& p) {
  namespace st = mas::serial::stream;
  st::Receiver rx;
  rx.feed(v.bytes.data(), v.bytes.size());
  std::string types;
  std::vector<int64_t> seqs;
  Bytes again;
  while (auto pk = rx.next()) {
    types += (types.empty() ? "" : ",") + std::string(st::to_string(pk->type));
    seqs.push_back(pk->seq);
    const auto b = st::encode(*pk);
    again.insert(again.end(), b.begin(), b.end());
  }
  if (rx.buffered() || rx.skipped()) p.push_back("not whole packets");
  same(p, "packets", seqs.size(), v.as_int("packets"));
  if (types != v.as_string("types")) p.push_back("types " + types);
  same_list(p, v, "seqs", seqs);
  if (again != v.bytes) p.push_back("re-encoding differs");
}

// All problems of one vector; empty when it conforms. Raw byte vectors carry no fields.
Problems check(const Vector& v) {
  Problems p;
  try {
    if (v.message == "serial.ascii.req") check_ascii_req(v, p);
    else if (v.message == "serial.ascii.reply") check_ascii_reply(v, p);
    else if (v.message == "serial.bin.req") check_bin_req(v, p);
    else if (v.message == "serial.bin.reply") check_bin_reply(v, p);
    else if (v.message == "serial.stream.pkt") check_stream_pkt(v, p);
    else if (v.message == "serial.stream") check_stream(v, p);
    else if (v.message != "serial.raw.req" && v.message != "serial.raw.reply") p.push_back("unknown message " + v.message);
  } catch (const std::exception& e) {  // a listed field missing or of the wrong type
    p.push_back(std::string("field error: ") + e.what());
  }
  return p;
}

std::string read_all(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace

TEST(SerialVectors, EveryVectorDecodesReencodesOrIsRejected) {
  const auto vecs = mas::vectors::load_named("serial.vec");
  ASSERT_GT(vecs.size(), 200u);
  std::map<std::string, int> checked;
  for (const auto& v : vecs) {
    for (const auto& problem : check(v)) ADD_FAILURE() << v.where() << ": " << problem;
    ++checked[v.message + (v.reject() ? " (reject)" : "")];
  }
  EXPECT_GT(checked["serial.bin.reply (reject)"], 0);
  EXPECT_GT(checked["serial.ascii.req (reject)"], 0);
  EXPECT_GT(checked["serial.stream.pkt"], 10);
  EXPECT_GT(checked["serial.stream.pkt (reject)"], 5);
  EXPECT_GT(checked["serial.stream"], 2);
  for (const auto& [m, n] : checked) std::cout << "  " << m << ": " << n << "\n";
}

TEST(SerialVectors, AnAlteredVectorFails) {
  const std::string text = read_all(mas::vectors::vectors_dir() + "/serial.vec");
  const std::pair<std::string, std::string> edits[] = {
      {"bin_n_r | serial.bin.reply | 64 00", "bin_n_r | serial.bin.reply | 65 00"},        // a prox value
      {"bin_chain | serial.bin.req | bc 64 00 9c ff", "bin_chain | serial.bin.req | bc 64 00 9c fe"},
      {"q,32767,-32768\" letter=\"q\" values=32767,-32768", "q,32767,-32768\" letter=\"q\" values=32767,-32767"},
      {"bin_i_rgb_r | serial.bin.reply | 01 28 28 f8*3200", "bin_i_rgb_r | serial.bin.reply | 01 28 28 f0 f8*3199"},
      {"ascii_unknown | serial.ascii.req | 47 0d", "ascii_unknown | serial.ascii.req | 41 0d"},  // now accepted
      {"pkt_reply | serial.stream.pkt | a4 4d", "pkt_reply | serial.stream.pkt | a4 4e"},  // CRC no longer fits
  };
  for (const auto& [from, to] : edits) {
    const auto at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    std::string altered = text;
    altered.replace(at, from.size(), to);
    std::size_t failing = 0;
    for (const auto& v : mas::vectors::parse_text(altered, "altered")) failing += check(v).empty() ? 0 : 1;
    EXPECT_EQ(failing, 1u) << "edit not caught: " << to;
  }
}

TEST(SerialStream, ReceiverFindsPacketsAgainAfterCorruptedAndLostBytes) {
  namespace st = mas::serial::stream;
  EXPECT_EQ(st::crc16(reinterpret_cast<const uint8_t*>("123456789"), 9), 0x29B1);
  Bytes wire;
  for (int k = 0; k < 30; ++k) {
    st::Sensors s;
    s.prox = std::array<int16_t, 8>{1, 2, 3, 4, 5, 6, 7, static_cast<int16_t>(k)};
    s.steps = std::array<int16_t, 2>{static_cast<int16_t>(k), -1};
    const auto a = st::encode(st::encode_sensors(static_cast<uint8_t>(2 * k), s));
    Packet img{st::Type::Image, static_cast<uint8_t>(2 * k + 1), Bytes(300, static_cast<uint8_t>(0xA2))};
    const auto b = st::encode(img);
    wire.insert(wire.end(), a.begin(), a.end());
    wire.insert(wire.end(), b.begin(), b.end());
  }
  wire[700] ^= 0x04;                                 // a flipped bit
  wire.erase(wire.begin() + 3000, wire.begin() + 3009);  // lost bytes
  st::Receiver rx;
  unsigned good = 0;
  for (std::size_t i = 0; i < wire.size(); i += 17) {
    rx.feed(wire.data() + i, std::min<std::size_t>(17, wire.size() - i));
    while (rx.next()) ++good;
  }
  EXPECT_GE(good, 56u);   // 60 sent, at most two per damage lost
  EXPECT_LT(good, 60u);
  EXPECT_GE(rx.seq_gaps(), 2u);
}
