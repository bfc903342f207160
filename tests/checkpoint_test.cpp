// Checkpoints: round trip, corruption, truncation, wrong architecture.
#include "src/rl/checkpoint.hpp"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "src/io/files.hpp"
#include "src/rl/trainer.hpp"
#include "tests/test_util.hpp"

namespace exac::rl {
namespace {

io::Config tiny_config() {
  io::Config c;
  c.env.name = "ChallengingCartPole-v1";
  c.train.num_envs = 4;
  c.train.n_steps = 8;
  c.train.episodes = 12;
  c.train.eval_every = 0;
  c.model.hidden = 16;
  return c;
}

std::string saved_checkpoint(const std::string& name) {
  const auto dir = exac::testing::temp_dir(name);
  Trainer t(tiny_config());
  t.run();
  t.save_checkpoint(dir + "/ck.pt");
  return dir + "/ck.pt";
}

std::string error_of(const std::string& path) {
  try {
    load_checkpoint(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(Checkpoint, RoundTripRestoresWeightsAndNormalizer) {
  const auto dir = exac::testing::temp_dir("ck_roundtrip");
  Trainer t(tiny_config());
  t.run();
  t.save_checkpoint(dir + "/ck.pt");
  const auto ck = load_checkpoint(dir + "/ck.pt");
  auto resumed = Trainer::resume(dir + "/ck.pt");
  EXPECT_EQ(resumed->parameters_crc(), t.parameters_crc());
  EXPECT_EQ(resumed->progress().episodes, t.progress().episodes);
  EXPECT_EQ(ck.config.model.hidden, 16);
  EXPECT_GT(ck.normalizer.count(), 1.0);
  EXPECT_FALSE(std::filesystem::exists(dir + "/ck.pt.tmp." + std::to_string(::getpid())));
}

TEST(Checkpoint, FlippedByteIsDetected) {
  const auto path = saved_checkpoint("ck_flip");
  std::string bytes = io::read_file(path);
  for (size_t at : {bytes.size() / 2, bytes.size() - 100, size_t{40}}) {
    std::string copy = bytes;
    copy[at] = static_cast<char>(copy[at] ^ 0x10);
    io::write_file_atomic(path + ".bad", copy);
    EXPECT_NE(error_of(path + ".bad").find("checksum"), std::string::npos) << error_of(path + ".bad");
  }
}

TEST(Checkpoint, TruncatedEmptyAndForeignFilesFailWithOneLine) {
  const auto path = saved_checkpoint("ck_trunc");
  const std::string bytes = io::read_file(path);
  for (size_t keep : {size_t{10}, size_t{30}, bytes.size() / 3, bytes.size() - 1}) {
    io::write_file_atomic(path + ".cut", bytes.substr(0, keep));
    const std::string e = error_of(path + ".cut");
    EXPECT_NE(e.find("truncated"), std::string::npos) << keep << ": " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos);
  }
  io::write_file_atomic(path + ".empty", "");
  EXPECT_NE(error_of(path + ".empty").find("empty"), std::string::npos);
  io::write_file_atomic(path + ".txt", "hello, this is not a checkpoint at all");
  EXPECT_NE(error_of(path + ".txt").find("not an exac checkpoint"), std::string::npos);
  EXPECT_NE(error_of(path + ".missing").find("cannot read"), std::string::npos);
}

TEST(Checkpoint, ArchitectureThatDoesNotMatchItsConfigIsRejected) {
  // A well-formed file (valid checksum) whose config says hidden = 32 while
  // the stored weights are 16 wide: torch::load alone would accept it.
  const auto path = saved_checkpoint("ck_arch");
  auto blob = io::decode_checkpoint(io::read_file(path), path);
  auto header = nlohmann::json::parse(blob.header);
  header["config"]["model"]["hidden"] = "32";
  blob.header = header.dump();
  io::write_file_atomic(path + ".arch", io::encode_checkpoint(blob));
  const std::string e = error_of(path + ".arch");
  EXPECT_NE(e.find("architecture mismatch"), std::string::npos) << e;
}

// Carried memory saved before model.critic_trains_memory existed trained the
// memory with the critic's gradient too, and resumes so; a new one keeps its
// setting.
TEST(Checkpoint, CarriedMemoryFromBeforeTheCriticRuleResumesAsItBegan) {
  const auto dir = exac::testing::temp_dir("ck_critic_rule");
  io::Config c = tiny_config();
  c.env.name = "CartPole-v1";
  c.model.kind = "model1";
  c.model.memory = "carried";
  c.train.bptt = 8;
  c.train.episodes = 2;
  Trainer t(c);
  t.run();
  t.save_checkpoint(dir + "/ck.pt");
  EXPECT_FALSE(load_checkpoint(dir + "/ck.pt").config.model.critic_trains_memory);
  auto blob = io::decode_checkpoint(io::read_file(dir + "/ck.pt"), dir + "/ck.pt");
  auto header = nlohmann::json::parse(blob.header);
  ASSERT_TRUE(header["config"]["model"].contains("critic_trains_memory"));
  header["config"]["model"].erase("critic_trains_memory");
  blob.header = header.dump();
  io::write_file_atomic(dir + "/old.pt", io::encode_checkpoint(blob));
  EXPECT_TRUE(load_checkpoint(dir + "/old.pt").config.model.critic_trains_memory);
  EXPECT_TRUE(Trainer::resume(dir + "/old.pt")->config().model.critic_trains_memory);
}

TEST(Checkpoint, UnsupportedVersionIsNamed) {
  const auto path = saved_checkpoint("ck_version");
  std::string bytes = io::read_file(path);
  bytes[8] = 9;  // format version field
  // Re-seal the checksum so that only the version is wrong.
  const uint32_t crc = io::crc32(bytes.data(), bytes.size() - 4);
  for (int i = 0; i < 4; ++i) bytes[bytes.size() - 4 + i] = static_cast<char>((crc >> (8 * i)) & 0xff);
  io::write_file_atomic(path + ".v9", bytes);
  EXPECT_NE(error_of(path + ".v9").find("format version 9"), std::string::npos);
}

}  // namespace
}  // namespace exac::rl
