// Config: TOML, flags, validation, the resolved round trip.
#include "src/io/config.hpp"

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
  for (const auto& f : config_fields()) {
    EXPECT_EQ(get_field(back, f.key), get_field(c, f.key)) << f.key;
    EXPECT_EQ(get_field(json_back, f.key), get_field(c, f.key)) << f.key;
  }
  EXPECT_EQ(back.train.lr, 1.0 / 3.0);
}

}  // namespace
}  // namespace exac::io
