#include "apps/cli/config.h"

#include <algorithm>
#include <filesystem>
#include <fmt/format.h>
#include <stdexcept>
#include <yaml-cpp/yaml.h>

namespace wallflow::loop {
namespace {

std::string NormaliseKey(std::string key) {
  std::replace(key.begin(), key.end(), '_', '-');
  return key;
}

std::string Where(const std::string& path, const YAML::Node& node) {
  return fmt::format("{}:{}", path, node.Mark().line + 1);
}

void Flatten(const std::string& path, const YAML::Node& map, const std::string& prefix,
             std::vector<ConfigEntry>& out) {
  for (const auto& kv : map) {
    const std::string key = prefix + NormaliseKey(kv.first.as<std::string>());
    const YAML::Node& value = kv.second;
    if (value.IsMap()) {
      Flatten(path, value, key + "-", out);
    } else if (value.IsSequence()) {
      std::string joined;
      for (const auto& item : value) {
        if (!item.IsScalar()) {
          throw std::runtime_error(
              fmt::format("{}: '{}' must be a list of scalars", Where(path, item), key));
        }
        if (!joined.empty()) joined += ',';
        joined += item.as<std::string>();
      }
      out.push_back({key, joined, Where(path, kv.first)});
    } else if (value.IsScalar()) {
      out.push_back({key, value.as<std::string>(), Where(path, kv.first)});
    } else {
      throw std::runtime_error(fmt::format("{}: '{}' has no value", Where(path, kv.first), key));
    }
  }
}

bool IsKeyValue(std::string_view arg) {
  if (arg.empty() || arg.front() == '-') return false;
  const auto eq = arg.find('=');
  if (eq == std::string_view::npos || eq == 0) return false;
  return std::all_of(arg.begin(), arg.begin() + static_cast<std::ptrdiff_t>(eq), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           c == '-' || c == '_';
  });
}

const CLI::Option* FindLong(const CLI::App& sub, const std::string& key) {
  if (key == "help" || key == "config") return nullptr;
  return sub.get_option_no_throw("--" + key);
}

bool IsFlag(const CLI::Option* opt) { return opt->get_expected_max() == 0; }

}  // namespace

std::vector<ConfigEntry> ReadConfigFile(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) {
    throw std::runtime_error(fmt::format("--config {}: no such file", path));
  }
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(
        fmt::format("{}:{}: malformed YAML: {}", path, e.mark.line + 1, e.msg));
  }
  std::vector<ConfigEntry> out;
  if (root.IsNull()) return out;  // An empty file sets nothing.
  if (!root.IsMap()) {
    throw std::runtime_error(
        fmt::format("{}: a config file must be a mapping of option: value", Where(path, root)));
  }
  Flatten(path, root, "", out);
  return out;
}

std::vector<std::string> ExpandArguments(const CLI::App& sub,
                                         const std::vector<std::string>& args) {
  std::vector<ConfigEntry> entries;
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string path;
    if (args[i] == "--config" && i + 1 < args.size()) {
      path = args[i + 1];
    } else if (args[i].rfind("--config=", 0) == 0) {
      path = args[i].substr(9);
    } else {
      continue;
    }
    auto file_entries = ReadConfigFile(path);
    entries.insert(entries.end(), file_entries.begin(), file_entries.end());
  }

  std::vector<std::string> out;
  auto append = [&](const ConfigEntry& e) {
    const CLI::Option* opt = FindLong(sub, e.key);
    if (opt == nullptr) {
      throw std::invalid_argument(fmt::format("{}: unknown setting '{}' for '{}' (see {} --help)",
                                              e.where, e.key, sub.get_name(), sub.get_name()));
    }
    if (IsFlag(opt)) {
      if (e.value == "true" || e.value == "1" || e.value == "yes" || e.value == "on") {
        out.push_back("--" + e.key);
      } else if (!(e.value == "false" || e.value == "0" || e.value == "no" || e.value == "off")) {
        throw std::invalid_argument(
            fmt::format("{}: '{}' is a flag: expected true or false, got '{}'", e.where, e.key,
                        e.value));
      }
      return;
    }
    out.push_back(fmt::format("--{}={}", e.key, e.value));
  };
  for (const auto& e : entries) append(e);

  bool previous_wants_value = false;
  for (const auto& arg : args) {
    if (!previous_wants_value && IsKeyValue(arg)) {
      const auto eq = arg.find('=');
      append({NormaliseKey(arg.substr(0, eq)), arg.substr(eq + 1),
              fmt::format("argument '{}'", arg)});
      continue;
    }
    out.push_back(arg);
    previous_wants_value = false;
    if (arg.rfind("--", 0) == 0 && arg.find('=') == std::string::npos && arg.size() > 2) {
      const CLI::Option* opt = sub.get_option_no_throw(arg);
      previous_wants_value = opt != nullptr && !IsFlag(opt);
    }
  }
  return out;
}

}  // namespace wallflow::loop
