#include "gait/json_text.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace gaitopt {
namespace {

std::string Nested(int depth) { return std::string(depth, '[') + std::string(depth, ']'); }

TEST(JsonTextTest, NestingUpToTheLimitParsesAndOneDeeperIsRefused) {
  EXPECT_TRUE(CheckJsonNesting(Nested(kMaxJsonDepth)).ok());
  Result<nlohmann::json> at_limit = ParseJsonText(Nested(kMaxJsonDepth));
  ASSERT_TRUE(at_limit.ok()) << at_limit.message();
  EXPECT_TRUE(at_limit->is_array());

  const Status deeper = CheckJsonNesting(Nested(kMaxJsonDepth + 1));
  EXPECT_EQ(deeper.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(deeper.message(), "nested deeper than 64 levels (at byte 64)");
}

TEST(JsonTextTest, HundredThousandLevelsAreRefusedWithoutParsing) {
  Result<nlohmann::json> deep = ParseJsonText("{\"a\": " + Nested(100000) + "}");
  ASSERT_FALSE(deep.ok());
  EXPECT_NE(deep.message().find("nested deeper than 64 levels"), std::string::npos);
  // Unbalanced: only opening brackets.
  EXPECT_FALSE(ParseJsonText(std::string(100000, '{')).ok());
}

TEST(JsonTextTest, BracketsInsideStringsDoNotCount) {
  const std::string text = "{\"a\": \"" + std::string(1000, '[') + "\\\"" + std::string(1000, '{') + "\"}";
  Result<nlohmann::json> parsed = ParseJsonText(text);
  ASSERT_TRUE(parsed.ok()) << parsed.message();
  EXPECT_EQ(parsed->at("a").get<std::string>().size(), 2001u);
}

TEST(JsonTextTest, InvalidJsonNamesTheParserPosition) {
  Result<nlohmann::json> bad = ParseJsonText("{not json");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad.message().rfind("not valid JSON: parse error at line 1, column 3: syntax error", 0), 0u) << bad.message();
  EXPECT_FALSE(ParseJsonText("").ok());
  EXPECT_FALSE(ParseJsonText("[1, 2").ok());
}

TEST(JsonTextTest, TextLargerThanTheLimitIsRefusedBeforeParsing) {
  const std::string big = "[\"" + std::string(kMaxJsonBytes, 'a') + "\"]";
  Result<nlohmann::json> refused = ParseJsonText(big);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(refused.message(), "is 16777220 bytes, more than the 16777216-byte limit of a JSON document");
  EXPECT_TRUE(ParseJsonText(big, big.size()).ok());
  EXPECT_FALSE(ParseJsonText("[1]", 2).ok());
}

class ReadTextFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("gaitopt-read-text-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) {
    const std::filesystem::path path = dir_ / name;
    std::ofstream(path, std::ios::binary) << text;
    return path.string();
  }
  std::filesystem::path dir_;
};

TEST_F(ReadTextFileTest, ReadsAWholeFileWithinTheLimit) {
  const std::string path = Write("ok.json", std::string(3000, 'x'));
  Result<std::string> text = ReadTextFile(path, "study file", 3000);
  ASSERT_TRUE(text.ok()) << text.message();
  EXPECT_EQ(text->size(), 3000u);
}

TEST_F(ReadTextFileTest, RefusesALargerFileBeforeReadingIt) {
  const std::string path = Write("big.json", std::string(3001, 'x'));
  Result<std::string> text = ReadTextFile(path, "study file", 3000);
  ASSERT_FALSE(text.ok());
  EXPECT_EQ(text.message(), "study file " + path + " is 3001 bytes, more than the 3000-byte limit");
}

TEST_F(ReadTextFileTest, NamesWhatCouldNotBeRead) {
  Result<std::string> missing = ReadTextFile((dir_ / "none.json").string(), "robot config", 100);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.code(), StatusCode::kIOError);
  EXPECT_EQ(missing.message(), "cannot read robot config " + (dir_ / "none.json").string() + ": No such file or directory");
  Result<std::string> directory = ReadTextFile(dir_.string(), "model file", 100);
  ASSERT_FALSE(directory.ok());
  EXPECT_EQ(directory.message(), "cannot read model file " + dir_.string() + ": it is a directory");
}

// A pipe has no size to check first: it is read up to the limit and no further.
TEST_F(ReadTextFileTest, StopsReadingAStreamAtTheLimit) {
  Result<std::string> text = ReadTextFile("/dev/zero", "study file", 1 << 20);
  ASSERT_FALSE(text.ok());
  EXPECT_EQ(text.message(), "study file /dev/zero is more than the 1048576-byte limit");
}

}  // namespace
}  // namespace gaitopt
