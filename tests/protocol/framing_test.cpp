#include "thermoform/protocol/framing.hpp"

#include <string>
#include <vector>

#include <gtest/gtest.h>

using thermoform::protocol::is_valid_utf8;
using thermoform::protocol::LineSplitter;

namespace {
struct Collector {
  std::vector<std::string> lines;
  int oversized = 0;
  LineSplitter splitter{[this](std::string_view l) { lines.emplace_back(l); }, [this] { ++oversized; }, 16};
};
}  // namespace

TEST(LineSplitter, SplitsAcrossArbitraryChunks)
{
  Collector c;
  const std::string stream = "{\"a\":1}\n{\"b\":2}\r\n\n{\"c\"";
  for (char ch : stream) {
    c.splitter.feed(std::string_view(&ch, 1));
  }
  ASSERT_EQ(c.lines.size(), 3U);
  EXPECT_EQ(c.lines[0], "{\"a\":1}");
  EXPECT_EQ(c.lines[1], "{\"b\":2}");
  EXPECT_EQ(c.lines[2], "");
  EXPECT_EQ(c.splitter.pending_bytes(), 4U);
  c.splitter.feed(":3}\n");
  ASSERT_EQ(c.lines.size(), 4U);
  EXPECT_EQ(c.lines[3], "{\"c\":3}");
}

TEST(LineSplitter, OversizedLineIsDiscardedAndReportedOnceThenStreamRecovers)
{
  Collector c;
  c.splitter.feed(std::string(10, 'x'));
  c.splitter.feed(std::string(10, 'y'));  // now 20 > 16
  c.splitter.feed(std::string(100, 'z'));
  EXPECT_EQ(c.oversized, 1);
  EXPECT_EQ(c.splitter.pending_bytes(), 0U);
  c.splitter.feed("zz\nok\n");
  EXPECT_EQ(c.oversized, 1);
  ASSERT_EQ(c.lines.size(), 1U);
  EXPECT_EQ(c.lines[0], "ok");
}

TEST(LineSplitter, LineExactlyAtCapIsAccepted)
{
  Collector c;
  c.splitter.feed(std::string(16, 'a') + "\n" + std::string(17, 'b') + "\n");
  ASSERT_EQ(c.lines.size(), 1U);
  EXPECT_EQ(c.lines[0].size(), 16U);
  EXPECT_EQ(c.oversized, 1);
}

TEST(LineSplitter, DefaultCapIsOneMebibyte)
{
  std::vector<std::string> lines;
  int oversized = 0;
  LineSplitter s([&](std::string_view l) { lines.emplace_back(l); }, [&] { ++oversized; });
  s.feed(std::string(1 << 20, 'a') + "\n");
  s.feed(std::string((1 << 20) + 1, 'a') + "\n");
  EXPECT_EQ(lines.size(), 1U);
  EXPECT_EQ(oversized, 1);
}

TEST(Utf8, AcceptsWellFormed)
{
  EXPECT_TRUE(is_valid_utf8(""));
  EXPECT_TRUE(is_valid_utf8("plain ascii"));
  EXPECT_TRUE(is_valid_utf8("\xC3\xA9t\xC3\xA9"));  // été
  EXPECT_TRUE(is_valid_utf8("\xE2\x82\xAC"));       // €
  EXPECT_TRUE(is_valid_utf8("\xF0\x9F\x98\x80"));   // U+1F600
  EXPECT_TRUE(is_valid_utf8("\xF4\x8F\xBF\xBF"));   // U+10FFFF
}

TEST(Utf8, RejectsMalformed)
{
  EXPECT_FALSE(is_valid_utf8("\x80"));              // lone continuation
  EXPECT_FALSE(is_valid_utf8("\xC3"));              // truncated
  EXPECT_FALSE(is_valid_utf8("\xC0\xAF"));          // overlong '/'
  EXPECT_FALSE(is_valid_utf8("\xE0\x80\xAF"));      // overlong
  EXPECT_FALSE(is_valid_utf8("\xED\xA0\x80"));      // surrogate D800
  EXPECT_FALSE(is_valid_utf8("\xF4\x90\x80\x80"));  // above U+10FFFF
  EXPECT_FALSE(is_valid_utf8("\xFF"));
  EXPECT_FALSE(is_valid_utf8("ok\xC3(x"));  // bad continuation
}
