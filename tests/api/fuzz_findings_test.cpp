// Regression tests for what the fuzzers (fuzz/) found, each with the input that showed it; the
// same inputs are in the fuzzers' seed corpora (fuzz/corpus/*/crash-*).
#include <gtest/gtest.h>

#include <string>

#include "pitlane/api/codec.hpp"

namespace pitlane::test {
namespace {

// nlohmann quotes the bytes it last read in a parse error as they are: half a UTF-8 character (or
// a stray byte) there made the malformed_json error unserialisable, and the CLI aborted printing it.
TEST(FuzzFindings, AParseErrorOnAByteThatIsNotUtf8StillSerialises) {
  for (const std::string& text : {std::string("{\"values\":\xA0{\"a\": 1}}"), std::string("{\"speed\": 40, \"ay\"\xBA 15}"),
                                 std::string("{\"a\": [3]\xFF\xFF\xFF"), std::string("{\"x\": 1, \xE2\x82}")}) {
    auto doc = api::parse_json(text);
    ASSERT_FALSE(doc.has_value());
    EXPECT_EQ(doc.error().code, "malformed_json");
    std::string body;
    EXPECT_NO_THROW(body = api::error_to_json(doc.error()).dump()) << doc.error().message;
    EXPECT_NE(body.find("<0x"), std::string::npos) << body;  // the byte is shown, escaped
  }
}

// Well-formed UTF-8 in the quoted bytes is kept as it is.
TEST(FuzzFindings, AParseErrorKeepsWellFormedUtf8) {
  auto doc = api::parse_json("{\"na\xC3\xAFve\": x}");
  ASSERT_FALSE(doc.has_value());
  EXPECT_EQ(doc.error().message.find("<0x"), std::string::npos) << doc.error().message;
  EXPECT_NO_THROW((void)api::error_to_json(doc.error()).dump());
}

}  // namespace
}  // namespace pitlane::test
