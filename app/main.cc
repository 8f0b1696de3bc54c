// atc: the command line of the Active Tool Control toolkit.
// Exit codes: 0 success, 2 bad usage, 1 failed work; errors on stderr in one line.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "atc/common/edit_distance.h"
#include "atc/common/version.h"

#include "command.h"

namespace atc::app {
namespace {
std::vector<CommandSetup>& Registry() {
  static std::vector<CommandSetup> registry;
  return registry;
}

std::string OneLine(std::string s) {
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return s;
}

// CLI11 answers a mistyped subcommand ("atc eval planes", "atc evla") with "A
// subcommand is required"; this walks the words before the first option and
// names the closest valid subcommand instead. Returns the message, or "" when
// every subcommand word is valid.
std::string SubcommandTypo(CLI::App& root, int argc, char** argv) {
  CLI::App* app = &root;
  std::string path = "atc";
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    if (word.empty() || word[0] == '-') return "";
    const std::vector<CLI::App*> subs = app->get_subcommands([](CLI::App*) { return true; });
    if (subs.empty() || app->get_require_subcommand_min() == 0) return "";
    const CLI::App* match = nullptr;
    const CLI::App* closest = nullptr;
    std::size_t best = 0;
    std::string names;
    for (const CLI::App* sub : subs) {
      if (sub->get_name() == word) match = sub;
      const std::size_t d = EditDistance(word, sub->get_name());
      if (closest == nullptr || d < best) {
        closest = sub;
        best = d;
      }
      names += (names.empty() ? "" : ", ") + sub->get_name();
    }
    if (match != nullptr) {
      app = app->get_subcommand(word);
      path += " " + word;
      continue;
    }
    std::string message = path + ": unknown subcommand '" + word + "'";
    // Suggest only a near miss (at most a third of the letters wrong, or two).
    if (best <= std::max<std::size_t>(2, word.size() / 3)) {
      message += "; did you mean '" + closest->get_name() + "'?";
    }
    return message + " (one of: " + names + "; " + path + " --help)";
  }
  return "";
}

}  // namespace

bool RegisterCommand(CommandSetup setup) {
  Registry().push_back(setup);
  return true;
}

}  // namespace atc::app

int main(int argc, char** argv) {
  CLI::App root{"atc: Active Tool Control for handheld robotic milling devices"};
  root.set_version_flag("--version", std::string("atc ") + atc::kVersion);
  root.require_subcommand(1);
  for (auto setup : atc::app::Registry()) setup(root);
  if (const std::string typo = atc::app::SubcommandTypo(root, argc, argv); !typo.empty()) {
    std::fprintf(stderr, "atc: error: %s\n", typo.c_str());
    return 2;
  }
  try {
    root.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = root.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "atc: error: %s\n", atc::app::OneLine(e.what()).c_str());
    return 1;
  }
  return 0;
}
