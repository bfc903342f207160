#include <csignal>

#include "src/io/config.hpp"
#include "tools/commands.hpp"

namespace exac::tools {
namespace {
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
extern "C" void on_stop_signal(int sig) {
  g_signal.store(sig);
  g_stop.store(true);
}
}  // namespace

const std::atomic<bool>& install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  return g_stop;
}

int stop_signal() { return g_signal.load(); }

void add_env_option_flags(CLI::App& cmd, std::map<std::string, std::string>& out) {
  for (const auto& f : io::config_fields()) {
    if (f.key.rfind("env.", 0) != 0 || f.key == "env.name") continue;
    const std::string key = f.key.substr(4);
    cmd.add_option_function<std::string>(
           "--" + f.key, [&out, key](const std::string& v) { out[key] = v; }, f.help)
        ->type_name("VALUE")
        ->group("Environment options");
  }
}

}  // namespace exac::tools
