// Serial codec behaviour beyond the golden vectors: batch sizes, image pixel order, ASCII
// parsing, firmware identification and rejection of malformed bytes.
#include <gtest/gtest.h>

#include "mas_protocol/serial.hpp"

using namespace mas::serial;

TEST(SerialCodec, PollBatchBytesAndReplySize) {
  BinRequest req;
  req.set_speeds(300, -2).get('N').get('Q');
  const Bytes b = encode(req);
  const Bytes want{0xBC, 0x2C, 0x01, 0xFE, 0xFF, 0xB2, 0xAF, 0x00};
  EXPECT_EQ(b, want);
  EXPECT_EQ(req.reply_bytes({}), 20u);
  auto back = decode_bin_request(b);
  ASSERT_TRUE(back) << back.error().detail;
  EXPECT_EQ(*back, req);
}

TEST(SerialCodec, ReplyIsLittleEndianAndSigned) {
  BinRequest req;
  req.get('Q').get('N');
  Bytes rep{0x01, 0x80, 0xFF, 0x7F};  // steps -32767, 32767
  for (int i = 0; i < 8; ++i) { rep.push_back(static_cast<uint8_t>(i)); rep.push_back(0x01); }
  auto r = decode_bin_reply(req, rep.data(), rep.size());
  ASSERT_TRUE(r) << r.error().detail;
  EXPECT_EQ((*r->steps)[0], -32767);
  EXPECT_EQ((*r->steps)[1], 32767);
  EXPECT_EQ((*r->prox)[3], 0x0103);
  auto again = encode_bin_reply(req, *r);
  ASSERT_TRUE(again);
  EXPECT_EQ(again.value(), rep);
  EXPECT_FALSE(decode_bin_reply(req, rep.data(), rep.size() - 1));
}

TEST(SerialCodec, Rgb565IsBigEndian) {
  Image img;
  img.mode = 1; img.width = 2; img.height = 1;
  img.pixels = {0xF8, 0x00, 0x07, 0xE0};  // pure red, pure green
  EXPECT_EQ(img.rgb(0, 0).r, 0xF8);
  EXPECT_EQ(img.rgb(0, 0).g, 0);
  EXPECT_EQ(img.rgb(1, 0).g, 0xFC);
  EXPECT_EQ(img.rgb(1, 0).b, 0);
  const Bytes w = encode(img);
  auto back = decode_image(w.data(), w.size());
  ASSERT_TRUE(back);
  EXPECT_EQ(*back, img);
  const Bytes bad_mode{2, 1, 1, 0};
  EXPECT_EQ(decode_image(bad_mode.data(), bad_mode.size()).error().reason, "bad_header");
  const Bytes short_px{1, 2, 2, 0, 0};
  EXPECT_EQ(decode_image(short_px.data(), short_px.size()).error().reason, "bad_size");
}

TEST(SerialCodec, RejectsMalformedBatches) {
  const Bytes no_term{0xB2, 0xAF};
  EXPECT_FALSE(decode_bin_request(no_term)->terminated);  // accepted: stock clients do this
  const Bytes truncated{0xBC, 0x01, 0x00};  // D with one argument byte then 0x00 eaten as arg
  EXPECT_EQ(decode_bin_request(truncated).error().reason, "truncated");
  const Bytes unknown{0xC5, 0x00};
  EXPECT_EQ(decode_bin_request(unknown).error().reason, "bad_command");
  const Bytes trailing{0xB2, 0x00, 0xB2};
  EXPECT_EQ(decode_bin_request(trailing).error().reason, "bad_format");
  const Bytes empty{0x00};
  EXPECT_EQ(decode_bin_request(empty).error().reason, "bad_size");
}

namespace {
Result<AsciiRequest> req_of(const std::string& s) {
  return decode_ascii_request(reinterpret_cast<const uint8_t*>(s.data()), s.size());
}
Result<AsciiReply> rep_of(const std::string& s) {
  return decode_ascii_reply(reinterpret_cast<const uint8_t*>(s.data()), s.size());
}
}  // namespace

TEST(SerialCodec, AsciiCommandsAndReplies) {
  const Bytes j = encode(CameraConfig{}.command(true));
  EXPECT_EQ(std::string(j.begin(), j.end()), "J,1,40,40,8,-1,-1\r");
  auto d = req_of("d,100,-100\r\n");
  ASSERT_TRUE(d) << d.error().detail;
  EXPECT_EQ(d->cmd.letter, 'D');
  EXPECT_EQ(d->cmd.args, (std::vector<int32_t>{100, -100}));
  EXPECT_EQ(req_of("D,1x,2\r")->cmd.args.size(), 0u);  // a malformed field ends the arguments
  EXPECT_EQ(req_of("#w,0\r")->cmd.name(), "#W");
  EXPECT_EQ(req_of("G\r").error().reason, "bad_command");
  EXPECT_EQ(req_of("N").error().reason, "no_terminator");
  EXPECT_EQ(req_of("N" + std::string(63, '1') + "\r").error().reason, "too_long");
  auto n = rep_of("n,1,2,3,4,5,6,7,-8\r\n");
  ASSERT_TRUE(n);
  EXPECT_EQ(n->values[7], -8);
  EXPECT_EQ(rep_of("n,1,2,3\r\n").error().reason, "bad_format");
  EXPECT_EQ(rep_of("q,1,2").error().reason, "bad_format");
  EXPECT_EQ(rep_of(std::string("k,\x01\r\n")).error().reason, "bad_format");
  auto v = rep_of("v,Version 1.0.0 epuck-mas sercom\r\nHW version: FFFF\r\n");
  ASSERT_TRUE(v);
  EXPECT_EQ(v->lines.size(), 2u);
  EXPECT_EQ(v->letter, "v");
}

TEST(SerialCodec, IdentifiesStockFirmwares) {
  auto g = identify("v,Version 1.2.2 August 2008 GCtronic", "HW version: FFFF");
  ASSERT_TRUE(g);
  EXPECT_EQ(g->kind, FirmwareKind::GCtronic);
  EXPECT_EQ(g->hw.value(), 0xFFFF);
  EXPECT_FALSE(g->has_watchdog());
  EXPECT_EQ(identify("v,Version 1.5.3 November 2016 (Webots)")->kind, FirmwareKind::Webots);
  EXPECT_EQ(identify("v,Version 2.0.0 January 2008")->kind, FirmwareKind::BTcom);
  EXPECT_FALSE(identify("v,Version 1.4.4 October 2013 (Webots)")->j_takes_origin());
  EXPECT_TRUE(identify("v,Version 1.5.3 November 2016 (Webots)")->j_takes_origin());
  EXPECT_EQ(identify("v,Version 1.0.0 epuck-mas sercom")->kind, FirmwareKind::Ours);
  EXPECT_FALSE(identify("z,Command not found"));
}
