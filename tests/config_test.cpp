// Config: TOML, flags, validation, the resolved round trip.
#include "src/io/config.hpp"
#include "src/io/toml_text.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "tests/test_util.hpp"

namespace exac::io {
namespace {

std::string write(const std::string& dir, const std::string& name, const std::string& text) {
  const std::string path = dir + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(Config, LoadsTomlAndFlagsOverride) {
  const auto dir = exac::testing::temp_dir("config_load");
  const auto path = write(dir, "a.toml",
                          "[env]\nname = \"CartPole-v1\"\nnoise_std = 0.02\n[model]\nhidden = 32\n"
                          "[train]\nlr = 3e-4\nepisodes = 10\nnormalize_advantages = false\n");
  Config c = load_config_file(path);
  EXPECT_EQ(c.env.name, "CartPole-v1");
  EXPECT_DOUBLE_EQ(c.env.resolve().number("noise_std"), 0.02);
  EXPECT_EQ(c.model.hidden, 32);
  EXPECT_DOUBLE_EQ(c.train.lr, 3e-4);
  EXPECT_FALSE(c.train.normalize_advantages);
  set_field(c, "train.lr", "0.01");
  EXPECT_DOUBLE_EQ(c.train.lr, 0.01);
  c.validate();
}

TEST(Config, RejectsUnknownKeysBadValuesAndBadToml) {
  const auto dir = exac::testing::temp_dir("config_bad");
  EXPECT_THROW(load_config_file(write(dir, "u.toml", "[train]\nlrr = 1\n")), UsageError);
  EXPECT_THROW(load_config_file(write(dir, "s.toml", "[trian]\nlr = 1\n")), UsageError);
  EXPECT_THROW(load_config_file(write(dir, "t.toml", "[train]\nlr = \"fast\"\n")), UsageError);
  try {
    load_config_file(write(dir, "x.toml", "[train]\nlr = = 1\n"));
    FAIL() << "expected a parse error";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_config_file(dir + "/missing.toml"), UsageError);
  Config c;
  c.train.episodes = -5;
  EXPECT_THROW(c.validate(), UsageError);
  c = Config{};
  set_field(c, "env.noise_std", "-1");
  EXPECT_THROW(c.validate(), UsageError);
  c = Config{};
  EXPECT_THROW(set_field(c, "train.episodes", "ten"), UsageError);
  EXPECT_THROW(set_field(c, "train.nope", "1"), UsageError);
  c.train.algorithm = "sarsa";
  EXPECT_THROW(c.validate(), UsageError);
}

// UTF-8 in comments and strings reaches toml++ as ASCII with the same
// meaning (src/io/toml_text.hpp); invalid UTF-8 is refused naming line and byte.
TEST(Config, Utf8CommentsAndStringsAreAccepted) {
  EXPECT_EQ(ascii_toml("\xEF\xBB\xBF[train] # caf\xC3\xA9\n", "a.toml"), "[train] # caf  \n");
  EXPECT_EQ(ascii_toml("a = \"\xC3\xA9\xF0\x9F\x98\x80\"\n", "a.toml"), "a = \"\\u00E9\\U0001F600\"\n");
  EXPECT_EQ(ascii_toml("a = 'c:\\x \"\xC3\xA9\"'\n", "a.toml"), "a = \"c:\\\\x \\\"\\u00E9\\\"\"\n");
  EXPECT_EQ(ascii_toml("a = '''it''s'''\n", "a.toml"), "a = \"\"\"it''s\"\"\"\n");
  EXPECT_EQ(ascii_toml("a = \"\\\"#\" # x\n", "a.toml"), "a = \"\\\"#\" # x\n");  // an escaped quote
  const auto dir = exac::testing::temp_dir("config_utf8");
  Config c = load_config_file(write(dir, "u.toml",
                                    "\xEF\xBB\xBF# r\xC3\xA9glages\n[env]\nname = 'CartPole-v1' # \xE2\x9C\x93\n"
                                    "[train]\nlr = 0.01  # \xD8\xA8\n"));
  EXPECT_EQ(c.env.name, "CartPole-v1");
  EXPECT_DOUBLE_EQ(c.train.lr, 0.01);
  const auto message = [&](const std::string& text) {
    try {
      (void)ascii_toml(text, "b.toml");
    } catch (const UsageError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("[train]\nlr = 1 # \xFF\n"), "config file 'b.toml' line 2: byte 0xFF is not valid UTF-8");
  EXPECT_EQ(message("# \xC0\xAF overlong\n"), "config file 'b.toml' line 1: byte 0xC0 is not valid UTF-8");
  EXPECT_EQ(message("# \xED\xA0\x80 surrogate\n"), "config file 'b.toml' line 1: byte 0xED is not valid UTF-8");
  EXPECT_EQ(message("# cut \xE2\x9C"), "config file 'b.toml' line 1: byte 0xE2 is not valid UTF-8");
  EXPECT_NE(message("[\xEF\xBA\xBF" "e&").find("line 1: '\xEF\xBA\xBF' outside a comment or string"),
            std::string::npos);
  EXPECT_NE(message(std::string("a = 1\n\0", 7)).find("line 2: a NUL byte"), std::string::npos);
}

TEST(Config, ResolvedTomlAndJsonRoundTrip) {
  const auto dir = exac::testing::temp_dir("config_roundtrip");
  Config c;
  c.env.name = "CartPole-v1";
  set_field(c, "env.regimes", "10:masspole=0.3");
  set_field(c, "env.mask_velocity", "true");
  c.train.lr = 1.0 / 3.0;
  c.model.activation = "relu";
  const Config back = load_config_file(write(dir, "r.toml", to_toml(c)));
  const Config json_back = from_json(to_json(c));
  const auto options = c.env.resolve().options;
  for (const auto& f : config_fields()) {
    // Options of other environments (a memory task's difficulty) are not CartPole's.
    if (f.key.rfind("env.", 0) == 0 && f.key != "env.name" && options.count(f.key.substr(4)) == 0) continue;
    EXPECT_EQ(get_field(back, f.key), get_field(c, f.key)) << f.key;
    EXPECT_EQ(get_field(json_back, f.key), get_field(c, f.key)) << f.key;
  }
  EXPECT_EQ(back.train.lr, 1.0 / 3.0);
}

}  // namespace
}  // namespace exac::io
