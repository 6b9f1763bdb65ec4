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
  EXPECT_EQ(decode_bin_request(no_term).error().reason, "no_terminator");
  const Bytes truncated{0xBC, 0x01, 0x00};  // D with one argument byte then 0x00 eaten as arg
  EXPECT_EQ(decode_bin_request(truncated).error().reason, "bad_size");
  const Bytes unknown{0xC5, 0x00};
  EXPECT_EQ(decode_bin_request(unknown).error().reason, "bad_command");
  const Bytes trailing{0xB2, 0x00, 0xB2};
  EXPECT_EQ(decode_bin_request(trailing).error().reason, "bad_terminator");
}

TEST(SerialCodec, AsciiCommandsAndReplies) {
  const Bytes j = encode(CameraConfig{}.command(true));
  EXPECT_EQ(std::string(j.begin(), j.end()), "J,1,40,40,8,-1,-1\r");
  auto d = decode_ascii_request("d,100,-100\r\n");
  ASSERT_TRUE(d);
  EXPECT_EQ(d->letter, 'D');
  EXPECT_EQ(d->args, (std::vector<int32_t>{100, -100}));
  EXPECT_FALSE(decode_ascii_request("D,1x,2\r"));
  auto n = parse_values("n,1,2,3,4,5,6,7,-8", 'n', 8);
  ASSERT_TRUE(n);
  EXPECT_EQ(n.value()[7], -8);
  EXPECT_FALSE(parse_values("n,1,2,3", 'n', 8));
  EXPECT_FALSE(parse_values("q,1,2", 'n', 2));
  EXPECT_FALSE(parse_ascii_reply(std::string("n,1\x01", 4)));
}

TEST(SerialCodec, IdentifiesStockFirmwares) {
  auto g = identify("v,Version 1.2.2 August 2008 GCtronic", "HW version: FFFF");
  ASSERT_TRUE(g);
  EXPECT_EQ(g->kind, FirmwareKind::GCtronic);
  EXPECT_EQ(g->hw.value(), 0xFFFF);
  EXPECT_FALSE(g->has_watchdog());
  EXPECT_EQ(identify("v,Version 1.5.3 November 2016 (Webots)")->kind, FirmwareKind::Webots);
  EXPECT_EQ(identify("v,Version 2.0.0 January 2008")->kind, FirmwareKind::BTcom);
  EXPECT_FALSE(identify("z,Command not found"));
}
