// Tests of the C++ golden-vector reader: the README's grammar, and file:line on bad input.
#include <gtest/gtest.h>

#include "mas_protocol/vectors.hpp"

using namespace mas::vectors;

TEST(VectorsReader, ParsesEveryValueKindAndRuns) {
  auto v = parse_text(
      "# comment\n\n"
      "a_1 | bus.pose | 01 ff*3 00 | x=1.5 n=-4 s=\"a \\\"b\\\\ c\" l=1,-2,3 reject=bad_size\n"
      "b | serial.bin.req |  | \n"
      "c | m | 7f |\n");
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0].name, "a_1");
  EXPECT_EQ(v[0].message, "bus.pose");
  EXPECT_EQ(v[0].bytes, (std::vector<std::uint8_t>{0x01, 0xff, 0xff, 0xff, 0x00}));
  EXPECT_DOUBLE_EQ(v[0].as_float("x"), 1.5);
  EXPECT_EQ(v[0].as_int("n"), -4);
  EXPECT_EQ(v[0].as_string("s"), "a \"b\\ c");
  EXPECT_EQ(v[0].as_ints("l"), (std::vector<std::int64_t>{1, -2, 3}));
  EXPECT_EQ(v[0].reject().value_or(""), "bad_size");
  EXPECT_EQ(v[0].line, 3);
  EXPECT_TRUE(v[1].bytes.empty());
  EXPECT_TRUE(v[1].fields.empty());
  EXPECT_FALSE(v[1].reject());
  EXPECT_EQ(v[2].bytes, (std::vector<std::uint8_t>{0x7f}));
}

TEST(VectorsReader, IntegerIsNotAFloatButAsFloatAcceptsIt) {
  auto v = parse_text("a | m | 00 | i=3 f=3.0 e=1e-3\n");
  EXPECT_TRUE(std::holds_alternative<std::int64_t>(v[0].fields.at("i")));
  EXPECT_TRUE(std::holds_alternative<double>(v[0].fields.at("f")));
  EXPECT_DOUBLE_EQ(v[0].as_float("i"), 3.0);
  EXPECT_DOUBLE_EQ(v[0].as_float("e"), 1e-3);
  EXPECT_THROW(v[0].as_int("f"), std::invalid_argument);
  EXPECT_THROW(v[0].as_int("missing"), std::out_of_range);
}

static std::string error_of(const std::string& text) {
  try {
    parse_text(text, "x.vec");
  } catch (const FormatError& e) {
    return e.what();
  }
  return "";
}

TEST(VectorsReader, MalformedFilesNameFileAndLine) {
  EXPECT_EQ(error_of("# c\na | m | zz | \n").rfind("x.vec:2: bad byte token", 0), 0u);
  EXPECT_EQ(error_of("a | m | 0F | \n").rfind("x.vec:1:", 0), 0u);       // upper case hex
  EXPECT_EQ(error_of("a | m | 00*0 | \n").rfind("x.vec:1:", 0), 0u);     // empty run
  EXPECT_EQ(error_of("a | m | 00\n").rfind("x.vec:1: want four", 0), 0u);
  EXPECT_EQ(error_of("A | m | 00 | \n").rfind("x.vec:1: bad vector name", 0), 0u);
  EXPECT_EQ(error_of("a | m | 00 | x\n").rfind("x.vec:1: field without", 0), 0u);
  EXPECT_EQ(error_of("a | m | 00 | s=\"open\n").rfind("x.vec:1: unterminated", 0), 0u);
  EXPECT_EQ(error_of("a | m | 00 | x=1 x=2\n").rfind("x.vec:1: duplicate field", 0), 0u);
  EXPECT_EQ(error_of("a | m | 00 | x=1,\n").rfind("x.vec:1: bad value", 0), 0u);
  EXPECT_EQ(error_of("a | m | 00 | \n\na | m | 01 | \n").rfind("x.vec:3: duplicate vector", 0),
            0u);
}

TEST(VectorsReader, MissingFileIsAnError) {
  EXPECT_THROW(load_file("/nonexistent/none.vec"), std::runtime_error);
}
