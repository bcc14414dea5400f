// core/base: the JSON writer and the command-line flags.
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "core/base/flags.h"
#include "core/base/json_writer.h"
#include "gtest/gtest.h"

namespace astroconv {
namespace {

TEST(JsonWriter, NestingSeparatorsAndValues) {
  JsonWriter w;
  w.BeginObject()
      .Key("a")
      .Int(-3)
      .Key("b")
      .BeginArray()
      .UInt(18446744073709551615ull)
      .Bool(true)
      .Null()
      .EndArray()
      .Key("c")
      .BeginObject()
      .EndObject()
      .Key("d")
      .Raw("[1,2]")
      .Key("e")
      .String("x")
      .EndObject();
  EXPECT_EQ(w.str(), R"({"a":-3,"b":[18446744073709551615,true,null],"c":{},"d":[1,2],"e":"x"})");
}

TEST(JsonWriter, StringsAreEscaped) {
  EXPECT_EQ(JsonEscape("a\"b\\c\n\t\x01/"), "\"a\\\"b\\\\c\\n\\t\\u0001/\"");  // quoted
  JsonWriter w;
  w.BeginArray().String("é ✓").EndArray();  // UTF-8 passes through
  EXPECT_EQ(w.str(), "[\"é ✓\"]");
}

// Numbers read back exactly, in the shortest form; non-finite ones are null.
TEST(JsonWriter, NumbersReadBackExactly) {
  for (double v :
       {0.1, 1.0 / 3.0, -2.5e-300, 6.02214076e23, 0.7635181382614651, 1e21, 123456789.0}) {
    const std::string text = JsonNumber(v);
    EXPECT_EQ(std::strtod(text.c_str(), nullptr), v) << text;
  }
  EXPECT_EQ(JsonNumber(0.1), "0.1");
  JsonWriter w;
  w.BeginArray()
      .Double(std::numeric_limits<double>::quiet_NaN())
      .Double(-std::numeric_limits<double>::infinity())
      .Double(2.0)
      .EndArray();
  EXPECT_EQ(w.str(), "[null,null,2]");
}

const std::vector<FlagSpec> kSpecs = {
    {"runs", true, "runs"}, {"json", false, "json"}, {"out-file", true, "file"}};

TEST(Flags, FormsOfFlagsAndPositionals) {
  auto f = Flags::Parse("simulate",
                        {"--runs", "5", "data.h5", "--json", "--out-file=a=b", "--", "-x"}, kSpecs);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->Get("runs"), "5");
  EXPECT_TRUE(f->Has("json"));
  EXPECT_EQ(f->Get("out-file"), "a=b");  // the first '=' splits
  EXPECT_EQ(f->positional(), (std::vector<std::string>{"data.h5", "--", "-x"}));
  EXPECT_EQ(f->Get("missing", "fallback"), "fallback");
}

TEST(Flags, MistakesAreNamed) {
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  for (const Case& c : std::vector<Case>{
           {{"--run", "5"}, "unknown flag --run for 'simulate' (see astroconv simulate --help)"},
           {{"--runs"}, "flag --runs needs a value"},
           {{"--runs", "1", "--runs", "2"}, "flag --runs given twice"},
           {{"--json=1"}, "flag --json takes no value"},
       }) {
    const auto f = Flags::Parse("simulate", c.args, kSpecs);
    EXPECT_EQ(f.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(f.status().message(), c.message);
  }
}

TEST(Flags, NumbersAreCheckedAgainstTheirRange) {
  const Flags f = *Flags::Parse("x", {"--runs", "12", "--out-file", "1e3"}, kSpecs);
  EXPECT_EQ(*f.Int("runs", 1, 1, 100), 12);
  EXPECT_EQ(*f.Int("json", 7, 1, 100), 7);  // absent: the fallback
  EXPECT_EQ(f.Int("runs", 1, 1, 10).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(*f.Double("out-file", 0, 0, 1e4), 1000.0);
  EXPECT_EQ(f.Double("out-file", 0, 0, 10).status().code(), absl::StatusCode::kInvalidArgument);
  const Flags g = *Flags::Parse("x", {"--runs", "12x"}, kSpecs);
  EXPECT_EQ(g.Int("runs", 1, 1, 100).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(g.UInt64("runs", 1).status().code(), absl::StatusCode::kInvalidArgument);
  const Flags h = *Flags::Parse("x", {"--runs", "nan"}, kSpecs);
  EXPECT_EQ(h.Double("runs", 0, 0, 1).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(Flags, EnvironmentFillsWhatTheCommandLineLeaves) {
  setenv("ASTROTEST_RUNS", "9", 1);
  setenv("ASTROTEST_JSON", "yes", 1);
  setenv("ASTROTEST_OUT_FILE", "env.h5", 1);
  Flags f = *Flags::Parse("x", {"--out-file", "cli.h5"}, kSpecs);
  const std::vector<std::string> used = f.FillFromEnvironment(kSpecs, "ASTROTEST_");
  EXPECT_EQ(used, (std::vector<std::string>{"ASTROTEST_RUNS", "ASTROTEST_JSON"}));
  EXPECT_EQ(f.Get("runs"), "9");
  EXPECT_TRUE(f.Has("json"));
  EXPECT_EQ(f.Get("out-file"), "cli.h5");  // the command line wins
  setenv("ASTROTEST_JSON", "0", 1);
  Flags g = *Flags::Parse("x", {}, kSpecs);
  g.FillFromEnvironment(kSpecs, "ASTROTEST_");
  EXPECT_FALSE(g.Has("json"));
  for (const char* v : {"ASTROTEST_RUNS", "ASTROTEST_JSON", "ASTROTEST_OUT_FILE"}) unsetenv(v);
  EXPECT_NE(FlagHelp(kSpecs).find("--runs V"), std::string::npos);
}

}  // namespace
}  // namespace astroconv
