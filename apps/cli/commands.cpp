#include "apps/cli/commands.h"

namespace wallflow::apps {

CLI::App* AddCommand(CLI::App& app, const std::string& name, std::string_view help,
                     std::string* config, bool last_wins) {
  if (help.starts_with('\n')) help.remove_prefix(1);
  if (help.ends_with('\n')) help.remove_suffix(1);
  CLI::App* sub = app.add_subcommand(name, std::string(help));
  if (last_wins) sub->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  if (config) {
    sub->add_option("--config", *config, "YAML file of option: value settings (lower precedence)");
  }
  return sub;
}

}  // namespace wallflow::apps
